"""Reading and writing files safely: the layer every other package reads and writes through.

    bounded.py   path ──read_bounded──▶ bytes, refusing a file past its kind's limit
    sniff.py     bytes ──looks_like──▶ "a .mot motion", "a JSON file", … for errors that say what was given
    atomic.py    atomic_output: a file or directory appears whole or not at all; write_bytes_atomically
    oserror.py   an OSError ──▶ one line naming the file (disk full, permission denied, …)
    jsonwords.py JSON values and schema errors in words a user can act on
"""
