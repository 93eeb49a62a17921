"""How many damaged CAN logs ``ftcnet log decode --strict`` lets pass (exit 0).

Run from the repository root::

    .venv/bin/python benchmarks/damaged_logs.py            # 40 cuts and 200 bit flips per format
    .venv/bin/python benchmarks/damaged_logs.py --show     # also print each flip that passes

The logs are the ASC and BLF of a 2 s ``paper_normal`` run (``ftcnet run --out``).
Each damaged copy is a cut at a seeded position or one bit flipped at a seeded
position and bit (``random.Random(seed)``); a copy passes when ``log decode --strict``
exits 0. A flip that passes changed nothing any check can see (see docs/design.md
§19.3); ``--show`` prints the line before and after for the ASC.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import random
import sys
import tempfile
from pathlib import Path


def _decode(path: Path) -> int:
    from ftcnet.cli import main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(["log", "decode", "--strict", str(path)])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cuts", type=int, default=40)
    ap.add_argument("--flips", type=int, default=200)
    ap.add_argument("--show", action="store_true")
    a = ap.parse_args(argv)
    from ftcnet.cli import main as ftcnet

    with tempfile.TemporaryDirectory(prefix="ftcnet-logs-") as tmp:
        folder = Path(tmp)
        logs = {}
        for fmt in ("asc", "blf"):
            out = folder / f"run_{fmt}"
            with contextlib.redirect_stdout(io.StringIO()):
                rc = ftcnet(["run", "paper_normal", "--set", "duration_s=2.0", "--set",
                             "windows=[]", "--set", f'outputs.can_log="{fmt}"', "--out",
                             str(out)])
            if rc != 0:
                sys.exit(f"the run for the {fmt} log failed ({rc})")
            logs[fmt] = (out / f"can.{fmt}").read_bytes()
        for fmt, raw in logs.items():
            rng = random.Random(a.seed)
            probe = folder / f"probe.{fmt}"
            assert _decode_bytes(probe, raw) == 0, "the intact log must pass"
            cut_pass = sum(
                _decode_bytes(probe, raw[: rng.randrange(100, len(raw) - 1)]) == 0
                for _ in range(a.cuts)
            )
            flip_pass = 0
            for _ in range(a.flips):
                b = bytearray(raw)
                i = rng.randrange(len(b))
                b[i] ^= 1 << rng.randrange(8)
                if _decode_bytes(probe, bytes(b)) == 0:
                    flip_pass += 1
                    if a.show and fmt == "asc":
                        s, e = raw.rfind(b"\n", 0, i) + 1, raw.find(b"\n", i)
                        print(f"  passes: {raw[s:e]!r} -> {bytes(b[s:e])!r}")
            print(f"{fmt}: {len(raw)} bytes; cuts passing --strict: {cut_pass} of {a.cuts}; "
                  f"single-bit flips passing: {flip_pass} of {a.flips}")
    return 0


def _decode_bytes(path: Path, data: bytes) -> int:
    path.write_bytes(data)
    return _decode(path)


if __name__ == "__main__":
    sys.exit(main())
