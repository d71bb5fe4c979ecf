"""What a picture frames and how, decided before GL starts.

    options.py   RenderOptions: every picture choice, checked, with its defaults
    figure.py    Figure (joints, parents, colours, radii), StickFigure's geometry, joint sizes
    summary.py   joint chunks ──summarise──▶ per-frame reductions (boxes, root path, Reach)
    camera.py    the fixed camera: axes, tangents, Reach ──fit_reach──▶ a camera pose
    follow.py    whether the camera follows (decide_follow), and the smoothed follow path
    ground.py    the floor: height, checker quad, the plain floor to the horizon
    plan.py      figure + options ──plan_view──▶ View (cameras, clip planes, floor, light);
                 view_record / pinned_view: a golden set's recorded view
"""
