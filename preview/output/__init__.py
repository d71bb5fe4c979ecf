"""Pixels to files, one module per format behind one writer contract.

    writer.py    Writer: open with the target, add frames in order, then commit() or abort()
    gif.py, png.py, apng.py, webp.py, mp4.py, sheet.py   one writer per format (ffmpeg.py: frames down
                 ffmpeg's pipe, for WebP and MP4)
    registry.py  WRITERS (kind → writer), output_kind, check_output_fits, open_writer, write_frames
    process.py   EncodingProcess: the same writers in a second process, frames through a shared ring
"""
