"""The repository's references to its design: inside the repository, to sections that exist."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Where the project's text lives: sources, scenarios, tests, docs, benchmarks, the build.
TEXT_FILES = [
    p
    for pattern in ("src/**/*.py", "src/**/*.toml", "src/**/*.dbc", "tests/**/*.py",
                    "docs/*.md", "benchmarks/*.py", "build_backend/*.py", "*.md", "*.py",
                    "pyproject.toml")
    for p in ROOT.glob(pattern)
    if ".venv" not in p.parts
]
_CITE = re.compile(r"docs/design\.md (?:§|section )(\d+(?:\.\d+)?)")


def _sections() -> set[str]:
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    return set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", text, flags=re.MULTILINE))


def test_design_sections_are_numbered() -> None:
    found = _sections()
    assert {"2", "3", "5", "6.2", "7.1", "7.5", "11", "12"} <= found


def test_every_cited_section_exists() -> None:
    sections = _sections()
    missing = []
    for p in TEXT_FILES:
        for m in _CITE.finditer(p.read_text(encoding="utf-8", errors="replace")):
            if m.group(1) not in sections:
                missing.append(f"{p.relative_to(ROOT)}: §{m.group(1)}")
    assert not missing, missing


def test_nothing_cites_a_path_outside_the_repository() -> None:
    bad = re.compile(r"DESIGN\.md|\.\./shared|STYLE\.md")
    this = Path(__file__).resolve()
    hits = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in TEXT_FILES if p.resolve() != this
        for i, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
        if bad.search(line)
    ]
    assert not hits, hits


# --- numpydoc entries with types -------------------------------------------------------
#: The packages and modules whose public docstrings are checked for typed numpydoc
#: entries (``name : type`` under Parameters/Attributes, a type under Returns/Yields).
#: Every package and module of ``src/ftcnet`` is listed (test_every_module_is_typed_checked).
TYPED_DOCS = ("actuator", "analysis", "campaign", "cli", "coordinator", "fieldbus", "hil", "imc",
              "plant", "sim", "__init__.py", "__main__.py", "_mypyc.py", "atomic.py",
              "checks.py", "errors.py", "progress.py", "rounding.py", "strategy.py",
              "workers.py")
_NAMED_SECTIONS = ("Parameters", "Other Parameters", "Attributes")
_TYPE_SECTIONS = ("Returns", "Yields")
_ALL_SECTIONS = {*_NAMED_SECTIONS, *_TYPE_SECTIONS, "Raises", "Examples", "Notes",
                 "See Also", "Warns", "References", "Methods"}


def _doc_sections(doc: str) -> dict[str, list[str]]:
    """Each numpydoc section of ``doc``: the lines at the section's own indentation."""
    lines = doc.expandtabs().splitlines()
    heads = [i for i in range(len(lines) - 1)
             if lines[i].strip() in _ALL_SECTIONS
             and set(lines[i + 1].strip()) == {"-"}]
    out: dict[str, list[str]] = {}
    for k, i in enumerate(heads):
        end = heads[k + 1] if k + 1 < len(heads) else len(lines)
        indent = len(lines[i]) - len(lines[i].lstrip())
        out[lines[i].strip()] = [s.strip() for s in lines[i + 2:end]
                                 if s.strip() and len(s) - len(s.lstrip()) == indent]
    return out


def _is_type(text: str) -> bool:
    """Whether ``text`` reads as a type (``float``, ``dict[str, float] | None``), not prose."""
    prev = None
    while prev != text:  # bracketed parts, quoted literals and roles count as one word
        prev = text
        text = re.sub(r"\[[^\[\]]*\]|\([^()]*\)|\{[^{}]*\}|`[^`]*`|\"[^\"]*\"|'[^']*'",
                      "X", text)
    pieces = re.split(r" \| | or |, ", text)
    return not text.endswith(".") and all(p and " " not in p for p in pieces)


def _untyped_entries(path: Path) -> list[str]:
    """The untyped numpydoc entries of the public functions, methods and classes of a file."""
    import ast

    found: list[str] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                continue
            if child.name.startswith("_"):
                continue
            name = prefix + child.name
            for section, entries in _doc_sections(ast.get_docstring(child) or "").items():
                for entry in entries:
                    if section in _NAMED_SECTIONS and " : " not in entry:
                        found.append(f"{name}: {section}: {entry!r}")
                    elif section in _TYPE_SECTIONS and " : " not in entry and not _is_type(entry):
                        found.append(f"{name}: {section}: {entry!r}")
            if isinstance(child, ast.ClassDef):
                visit(child, name + ".")

    visit(ast.parse(path.read_text(encoding="utf-8")), "")
    return found


def test_the_type_check_finds_untyped_entries(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text(
        'def f(a, b):\n    """F.\n\n    Parameters\n    ----------\n    a : int\n        A.\n'
        '    b:\n        B.\n\n    Returns\n    -------\n    The sum of both.\n    """\n'
        'def _g(a):\n    """G.\n\n    Parameters\n    ----------\n    a\n        A.\n    """\n'
        'def h():\n    """H.\n\n    Returns\n    -------\n    dict[str, float] | None\n'
        '        What.\n    """\n',
        encoding="utf-8",
    )
    assert _untyped_entries(bad) == ["f: Parameters: 'b:'", "f: Returns: 'The sum of both.'"]


def test_public_docstrings_give_types() -> None:
    src = ROOT / "src" / "ftcnet"
    files = [f for name in TYPED_DOCS
             for f in (sorted((src / name).rglob("*.py")) if (src / name).is_dir()
                       else [src / name])]
    assert len(files) > 60
    untyped = [f"{f.relative_to(src)}: {e}" for f in files for e in _untyped_entries(f)]
    assert not untyped, untyped


def test_every_module_is_typed_checked() -> None:
    src = ROOT / "src" / "ftcnet"
    listed = {f for name in TYPED_DOCS
              for f in (set((src / name).rglob("*.py")) if (src / name).is_dir()
                        else {src / name})}
    missing = sorted(str(f.relative_to(src)) for f in src.rglob("*.py") if f not in listed)
    assert not missing, missing


# --- numpydoc Parameters sections: present, and naming exactly the arguments ----------
def _all_modules() -> list[Path]:
    """The modules whose public functions, methods and classes must document their
    arguments: every module of ``src/ftcnet``, the generated ones included (their
    docstrings come from the generator's templates), so a new module is checked without
    being listed."""
    return sorted((ROOT / "src" / "ftcnet").rglob("*.py"))


def _arguments(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    """The names of a function's arguments, ``self`` and ``cls`` left out, ``*args`` and
    ``**kwargs`` by their bare names."""
    a = fn.args
    names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)
             if x.arg not in ("self", "cls")]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return names


def _documented(doc: str) -> list[str] | None:
    """The names a docstring's Parameters (and Other Parameters) entries give, or None
    without a Parameters section (``a, b : float`` gives both; ``**kw : Any`` gives kw)."""
    sections = _doc_sections(doc)
    if "Parameters" not in sections:
        return None
    return [name.strip().lstrip("*")
            for entry in (*sections["Parameters"], *sections.get("Other Parameters", []))
            for name in entry.split(" : ")[0].split(",")]


def _public_callables(
    tree: ast.Module,
) -> list[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef, list[str] | None]]:
    """Each public function, method and class of a module with its arguments (a class:
    its own ``__init__``'s, None without one), methods of public classes only."""
    found: list[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef,
                      list[str] | None]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                continue
            if child.name.startswith("_"):
                continue
            if isinstance(child, ast.ClassDef):
                init = next((c for c in child.body if isinstance(c, ast.FunctionDef)
                             and c.name == "__init__"), None)
                found.append((prefix + child.name, child,
                              None if init is None else _arguments(init)))
                visit(child, prefix + child.name + ".")
            else:
                found.append((prefix + child.name, child, _arguments(child)))

    visit(tree, "")
    return found


def _without_parameters(path: Path) -> list[str]:
    """Public functions and methods of a file that take arguments but document none, and
    public classes whose ``__init__`` takes arguments with no Parameters section."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [name for name, node, args in _public_callables(tree)
            if args and _documented(ast.get_docstring(node) or "") is None]


def _fields(cls: ast.ClassDef, tree: ast.Module) -> set[str]:
    """The annotated class-level names of a class and of its bases defined in the module
    (a dataclass's fields)."""
    classes = {c.name: c for c in ast.walk(tree) if isinstance(c, ast.ClassDef)}
    out: set[str] = set()
    todo, seen = [cls], set()
    while todo:
        c = todo.pop()
        if c.name in seen:
            continue
        seen.add(c.name)
        out |= {s.target.id for s in c.body
                if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)}
        todo += [classes[b.id] for b in c.bases if isinstance(b, ast.Name) and b.id in classes]
    return out


def _parameter_mismatches(path: Path) -> list[str]:
    """Parameters sections that name something other than the arguments: a documented
    name that is no argument, or an argument left out (a class without ``__init__``: a
    documented name that is none of its fields)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for name, node, args in _public_callables(tree):
        documented = _documented(ast.get_docstring(node) or "")
        if documented is None:
            continue
        if args is None:  # a dataclass, a NamedTuple: its fields are its arguments
            assert isinstance(node, ast.ClassDef)
            args = sorted(_fields(node, tree))
            missing: list[str] = []
        else:
            missing = [a for a in args if a not in documented]
        extra = [d for d in documented if d not in args]
        if extra:
            out.append(f"{name}: documents {extra}, not arguments of it")
        if missing:
            out.append(f"{name}: does not document {missing}")
    return out


def test_the_parameter_checks_find_gaps_and_mismatches(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text(
        'def f(a, *, b=1):\n    """F."""\n'
        'def g(a, b):\n    """G.\n\n    Parameters\n    ----------\n    a, c : int\n'
        '        A.\n    """\n'
        'def h(*args, **kw):\n    """H.\n\n    Parameters\n    ----------\n'
        '    *args : int\n        A.\n    **kw : int\n        K.\n    """\n'
        'def _private(a):\n    """P."""\n'
        'class C:\n    """C."""\n    def __init__(self, x):\n        pass\n'
        '    def m(self, y):\n        """M."""\n    def n(self):\n        """N."""\n'
        'class D:\n    """D.\n\n    Parameters\n    ----------\n    x : int\n        X.\n'
        '    z : int\n        Z.\n    """\n    x: int\n'
        'class _Hidden:\n    def m(self, y):\n        pass\n',
        encoding="utf-8",
    )
    assert _without_parameters(bad) == ["f", "C", "C.m"]
    assert _parameter_mismatches(bad) == [
        "g: documents ['c'], not arguments of it",
        "g: does not document ['b']",
        "D: documents ['z'], not arguments of it",
    ]


def test_functions_with_arguments_document_them() -> None:
    files = _all_modules()
    assert len(files) > 60 and any(f.name == "_generated_codec.py" for f in files)
    missing = [f"{f.relative_to(ROOT / 'src' / 'ftcnet')}: {fn}"
               for f in files for fn in _without_parameters(f)]
    assert not missing, missing


#: Longest module docstring, in lines (issue 12 item 7): what the module is and does; the
#: reasons behind it belong in docs/design.md.
MAX_MODULE_DOCSTRING_LINES = 14


def _module_docstring_problems(src: Path) -> list[str]:
    """Modules under ``src`` without a docstring or with one over the limit."""
    import ast

    problems = []
    for f in sorted(src.rglob("*.py")):
        doc = ast.get_docstring(ast.parse(f.read_text(encoding="utf-8")), clean=False)
        name = str(f.relative_to(src))
        if not doc or not doc.strip():
            problems.append(f"{name}: no module docstring")
            continue
        n = len(doc.strip().splitlines())
        if n > MAX_MODULE_DOCSTRING_LINES:
            problems.append(f"{name}: module docstring of {n} lines "
                            f"(at most {MAX_MODULE_DOCSTRING_LINES})")
    return problems


def test_module_docstrings_are_short_and_present() -> None:
    # every module, the generated codec and stuffing counters included (their generator
    # writes a short docstring; tests/fieldbus/test_generated.py keeps them its output)
    assert not _module_docstring_problems(ROOT / "src" / "ftcnet")


def test_module_docstring_check_finds_a_long_or_missing_one(tmp_path: Path) -> None:
    (tmp_path / "short.py").write_text('"""One line."""\n', encoding="utf-8")
    body = "\n".join(f"line {i}" for i in range(MAX_MODULE_DOCSTRING_LINES))
    (tmp_path / "long.py").write_text(f'"""Title.\n{body}\n"""\n', encoding="utf-8")
    (tmp_path / "none.py").write_text("X = 1\n", encoding="utf-8")
    assert _module_docstring_problems(tmp_path) == [
        f"long.py: module docstring of {MAX_MODULE_DOCSTRING_LINES + 1} lines "
        f"(at most {MAX_MODULE_DOCSTRING_LINES})",
        "none.py: no module docstring",
    ]


def test_documented_parameters_are_the_arguments() -> None:
    files = _all_modules()
    assert len(files) > 60
    wrong = [f"{f.relative_to(ROOT / 'src' / 'ftcnet')}: {e}"
             for f in files for e in _parameter_mismatches(f)]
    assert not wrong, wrong
