"""Motions into and out of other tools' formats.

    bvh_motion.py    BVH MOTION ──bvh_local_pose, resample──▶ pose values at 30 fps
    encode.py        pose values ──encode_pose──▶ Motion (each curve in the smallest family that fits)
    gltf.py          Motion + Skeleton or Model ──motion_to_gltf, model_motion_to_gltf──▶ glTF 2.0
    gltf_document.py pose + mesh ──gltf_document, save_gltf──▶ .glb / .gltf (nothing above the pose)
    figure_mesh.py   the drawn stick figure as one mesh in the bind pose
    dump.py          Motion ──curve_table, dump_document, write_json, write_csv──▶ rows, JSON, CSV
"""
