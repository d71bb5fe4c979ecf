"""A command's inputs read as the library's objects, the same for every command and for the check.

    load.py   a motion path ──read_motion──▶ Motion; a rig path ──load_rig──▶ Skeleton;
              --skeleton / --model ──load_drawn──▶ (Skeleton, Model);
              --start / --end / --fps / --speed ──motion_times──▶ the motion frames shown
"""
