"""Write the fieldbus's generated modules: ``python -m ftcnet.fieldbus.generate``.

The source comes from :mod:`ftcnet.fieldbus.codegen`. Regenerate after editing
``ftcnet.dbc`` or the code generator (a test fails until you do)::

    python -m ftcnet.fieldbus.generate          # write the two modules
    python -m ftcnet.fieldbus.generate --check  # exit 1 if they differ
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ftcnet.fieldbus.codegen import codec_module_source, stuffing_module_source
from ftcnet.fieldbus.database import dbc_sha256

__all__ = [
    "CODEC_MODULE",
    "STUFFING_MODULE",
    "codec_module_source",
    "dbc_sha256",
    "main",
    "stuffing_module_source",
]

_HERE = Path(__file__).resolve().parent
#: The generated codec of the package's DBC.
CODEC_MODULE = _HERE / "_generated_codec.py"
#: The generated frame-length counters.
STUFFING_MODULE = _HERE / "_generated_stuffing.py"


def main(argv: list[str] | None = None) -> int:
    """Write (or with ``--check`` compare) the two generated modules; 1 if they differ.

    Parameters
    ----------
    argv : list[str] | None, optional
        The arguments (``--check`` or none); None (the default) is ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: 1 with ``--check`` when a module differs, else 0.
    """
    ap = argparse.ArgumentParser(prog="python -m ftcnet.fieldbus.generate",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare, do not write")
    args = ap.parse_args(argv)
    stale = []
    for path, source in ((CODEC_MODULE, codec_module_source()),
                         (STUFFING_MODULE, stuffing_module_source())):
        if path.exists() and path.read_text(encoding="utf-8") == source:
            continue
        stale.append(path)
        if not args.check:
            path.write_text(source, encoding="utf-8")
    verb = "differ" if args.check else "written"
    for path in stale:
        print(f"{path.name}: {verb}")
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    raise SystemExit(main())
