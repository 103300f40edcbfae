"""One module per ``lang2ltl`` subcommand (see ``lang2ltl.cli``), and what several share."""
from __future__ import annotations


def video_size(text: str) -> tuple[int, int]:
    """``--size WxH`` (``run``, ``simulate``) as (width, height) pixels; bad input otherwise."""
    from lang2ltl.errors import BadInput
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise BadInput(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 480x360") from None
    return w, h
