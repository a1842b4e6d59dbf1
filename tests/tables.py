"""Shared by the analysis scripts of tests/: a CSV written atomically."""
import pathlib


def write_atomic(out: pathlib.Path, lines: list[str]) -> None:
    """Writes `lines` as `out` (temp file, then rename) and prints them."""
    tmp = out.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.rename(out)
    print("\n".join(lines))
