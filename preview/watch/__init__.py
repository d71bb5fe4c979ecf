"""A render again on every save.

    loop.py      the files a render reads ──file_events (watchfiles), settle──▶ render() ──▶ Render
    serve.py     LatestPage: the latest output on a page at 127.0.0.1 that reloads itself
"""
