"""Several motions at once: one job per motion, here or in worker processes.

    jobs.py      a motion ──run_job──▶ JobResult (the verdict and its line)
    workers.py   jobs ──--jobs N processes, forked from a forkserver──▶ results in order
    preload.py   what the forkserver imports once (numpy, trimesh, pyrender for the backend)
    shard.py     --shard K/N: which motions this shard takes
"""
