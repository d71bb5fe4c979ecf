"""Posing: numbers in, arrays out; no files, no GL.

    Motion ──sample.sample_channels──▶ channels (F, C) at the frames shown
    channels + Skeleton ──pose.pose_channels──▶ Pose (F, B, 9) ──.world / .joints──▶ (F, B, 4, 4), (F, B, 3)
    Motion + Skeleton ──posed.PosedMotion, checked_poses──▶ joints a chunk of frames at a time (with the
                        warnings posing owes the user); posed.pose_motion for the whole (F, B, 3)
    Model meshes + Pose ──skin.Skin──▶ skin matrices, skinned vertices (F, V, 3)
"""
