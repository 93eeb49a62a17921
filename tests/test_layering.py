"""The layering of docs/design.md §2, checked on the source: no module imports upward.

Every module of ``src/ftcnet`` is parsed and every import in it is collected, at any
depth: module level, inside functions and methods (the "lazy" imports that hid the
sim <-> analysis cycle of review finding 6) and under ``if TYPE_CHECKING:``. An import
of another ftcnet package is allowed only if that package's layer is strictly below
the importing package's layer (a package may always import itself). The table is
docs/design.md §2's; ``ftcnet.checks`` and ``ftcnet.atomic`` sit with ``ftcnet.errors`` at
the bottom (they import only the exception tree), as do ``ftcnet._mypyc`` (the
compiled build's decorator) and ``ftcnet.rounding``; ``python -m ftcnet`` at the top.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "ftcnet"

#: docs/design.md §2, lowest first. Same-layer packages may not import each other either.
LAYERS: dict[str, float] = {
    "errors": 1,
    "_mypyc": 1,  # the compiled build's decorator (imports nothing of ftcnet)
    "rounding": 1,  # round_half_even, for the encoders and the sensors (imports nothing)
    "strategy": 1,  # the strategies and the defaults nodes and coordinator share
    "checks": 1.5,  # argument checks raising ftcnet.errors
    "atomic": 1.5,  # atomic file and folder writes (docs/design.md §12)
    "progress": 1,  # the progress displays of long commands (imports nothing of ftcnet)
    "workers": 1,  # process pools whose workers die with their parent (design.md §19)
    "imc": 2,
    "plant": 2,
    "fieldbus": 2,
    "actuator": 3,
    "coordinator": 3,
    "sim": 4,
    "analysis": 5,
    "hil": 5,  # the HIL rig: the engine's wiring of the parts, in processes on python-can
    "campaign": 5.5,  # campaigns: runs the engine and scores with ftcnet.analysis
    "cli": 6,
    "__main__": 7,
}
#: The top-level package itself (``ftcnet/__init__.py``: the version) is below all.
ROOT_LAYER = 0
#: Same-layer imports docs/design.md §2 allows: the plant's models are ftcnet.imc process
#: models (imc "must not know plants", not the other way round).
SAME_LAYER_ALLOWED: frozenset[tuple[str, str]] = frozenset({("plant", "imc")})


def _package_of(path: Path) -> str:
    rel = path.relative_to(SRC)
    return "" if rel.parts == ("__init__.py",) else rel.parts[0].removesuffix(".py")


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in the file, at any depth."""
    return _imports_of(
        path.read_text(encoding="utf-8"), _module_name(path), path.name == "__init__.py"
    )


def _imports_of(text: str, module: str, is_pkg: bool) -> list[tuple[int, str]]:
    tree = ast.parse(text)
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the importing module
                base = module.split(".")
                base = base if is_pkg else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            out.append((node.lineno, target))
            # ``from ftcnet import sim`` imports the subpackage ftcnet.sim (but
            # ``from ftcnet import __version__`` only the root package)
            if target == "ftcnet":
                out += [
                    (node.lineno, f"ftcnet.{a.name}") for a in node.names
                    if (SRC / a.name).is_dir() or (SRC / f"{a.name}.py").is_file()
                ]
    return out


def _layer(pkg: str) -> float:
    return ROOT_LAYER if pkg == "" else LAYERS[pkg]


def _modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_package_has_a_layer() -> None:
    unknown = sorted({_package_of(p) for p in _modules()} - {"", *LAYERS})
    assert not unknown, f"add these packages to docs/design.md §2 and LAYERS: {unknown}"


def test_the_walk_sees_function_local_and_type_checking_imports() -> None:
    # The checker itself must see what review finding 6 found: an import inside a
    # method, one under TYPE_CHECKING, relative ones, and ``from ftcnet import pkg``.
    src = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from ftcnet.cli import main\n"
        "class R:\n    def plot(self):\n        from ftcnet.analysis.figures import f\n"
        "from . import scenario\n"
        "from ..fieldbus import canlog\n"
        "from ftcnet import analysis, __version__\n"
    )
    found = _imports_of(src, "ftcnet.sim.result", is_pkg=False)
    assert (3, "ftcnet.cli") in found
    assert (6, "ftcnet.analysis.figures") in found
    assert (7, "ftcnet.sim") in found
    assert (8, "ftcnet.fieldbus") in found
    assert (9, "ftcnet.analysis") in found
    assert (9, "ftcnet.__version__") not in found


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(SRC)))
def test_no_module_imports_a_higher_or_sibling_layer(path: Path) -> None:
    pkg = _package_of(path)
    here = _layer(pkg)
    bad = []
    for line, target in _imports(path):
        parts = target.split(".")
        if parts[0] != "ftcnet" or len(parts) == 1:
            continue
        other = parts[1]
        if other in ("", pkg) or other == "scenarios":
            continue
        if other not in LAYERS:
            bad.append(f"line {line}: {target} (no layer)")
        elif LAYERS[other] > here or (
            LAYERS[other] == here and (pkg, other) not in SAME_LAYER_ALLOWED
        ):
            bad.append(f"line {line}: {target} (layer {LAYERS[other]:g} >= {here:g})")
    assert not bad, f"{path.relative_to(SRC)} (layer {here:g}, {pkg or 'ftcnet'}) imports " + (
        "; ".join(bad)
    )
