"""Expressions of a campaign spec: ``derive`` values and ``require`` constraints.

:class:`Expression` evaluates a short expression over the run's scenario table and the
case's variables, in a subset of Python syntax, e.g.
``faults[1].onset_s >= faults[0].onset_s + 20 and faults[1].actuator != faults[0].actuator``.
Allowed: numbers, strings, ``True``/``False``, names (a case variable, else a top-level
scenario key), ``.key`` and ``[index]`` into tables and lists, ``+ - * / // % **``
(a result of at most :data:`MAX_POW_BITS` bits), comparisons (chained), ``and``/``or``/``not``,
``x if c else y``, list and table literals, and the functions ``min``, ``max``, ``abs``,
``round``, ``int``, ``float``. Nothing else: no attribute of a Python object, no call
of anything but those six, so a spec file cannot run code; anything else is an
:class:`ExpressionError`. Why written by hand on :mod:`ast`, and the envelope's uses:
docs/design.md §14.2.
"""

from __future__ import annotations

import ast
import copy
import math
import operator
from collections.abc import Callable, Mapping
from typing import Any

from ftcnet.errors import InputError

__all__ = ["Expression", "ExpressionError"]


class ExpressionError(InputError):
    """An expression of a campaign spec is malformed or cannot be evaluated."""


#: Largest integer a ``**`` may produce, in bits (``2 ** 10 ** 9`` would hang the planner).
MAX_POW_BITS = 4096


def _pow(a: Any, b: Any) -> Any:
    """``a ** b``, refused for an integer result of more than :data:`MAX_POW_BITS` bits."""
    if (isinstance(a, int) and isinstance(b, int) and b > 0 and abs(a) > 1
            and (abs(a).bit_length() - 1) * b > MAX_POW_BITS):
        raise ValueError(f"{a} ** {b} has more than {MAX_POW_BITS} bits")
    return operator.pow(a, b)


_BINOPS: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv,
    ast.Mod: operator.mod,
    ast.Pow: _pow,
}
_CMPOPS: dict[type[ast.cmpop], Callable[[Any, Any], Any]] = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.In: lambda a, b: a in b,
    ast.NotIn: lambda a, b: a not in b,
}
_FUNCS: dict[str, Callable[..., Any]] = {
    "min": min, "max": max, "abs": abs, "round": round, "int": int, "float": float,
}


class Expression:
    """One parsed expression, evaluated on a scenario table and variables.

    Parameters
    ----------
    text : str
        The expression (see the module docstring for the syntax).
    where : str
        What to name in error messages (``"cases[2].derive.faults.1.onset_s"``).

    Raises
    ------
    ExpressionError
        If the text is not valid syntax or uses anything outside the subset.
    """

    def __init__(self, text: str, where: str) -> None:
        if not isinstance(text, str):
            raise ExpressionError(f"{where}: must be an expression string, got {text!r}")
        self.text = text
        self.where = where
        try:
            self._tree = ast.parse(text.strip(), mode="eval").body
        except SyntaxError as exc:
            raise ExpressionError(f"{where}: not a valid expression: {exc.msg}: {text!r}") from None
        self._check(self._tree)

    def _check(self, node: ast.AST) -> None:
        allowed = (
            ast.Constant, ast.Name, ast.Attribute, ast.Subscript, ast.BinOp, ast.UnaryOp,
            ast.BoolOp, ast.Compare, ast.IfExp, ast.List, ast.Tuple, ast.Dict, ast.Call,
            ast.Load, ast.operator, ast.unaryop, ast.boolop, ast.cmpop,
        )
        for sub in ast.walk(node):
            if not isinstance(sub, allowed):
                raise ExpressionError(
                    f"{self.where}: {type(sub).__name__} is not allowed in an expression: "
                    f"{self.text!r}"
                )
            if isinstance(sub, ast.Call) and not (
                isinstance(sub.func, ast.Name) and sub.func.id in _FUNCS and not sub.keywords
            ):
                raise ExpressionError(
                    f"{self.where}: only {', '.join(sorted(_FUNCS))} may be called: "
                    f"{self.text!r}"
                )
            if isinstance(sub, ast.BinOp) and type(sub.op) not in _BINOPS:
                raise ExpressionError(
                    f"{self.where}: operator {type(sub.op).__name__} is not allowed: "
                    f"{self.text!r}"
                )

    def evaluate(self, table: Mapping[str, Any], variables: Mapping[str, Any]) -> Any:
        """The value of the expression (a deep copy, never an alias into ``table``).

        Parameters
        ----------
        table : Mapping[str, Any]
            The run's scenario table: a name that is not a variable is its top-level key.
        variables : Mapping[str, Any]
            The case's drawn variables, by name.

        Returns
        -------
        Any
            The value.

        Raises
        ------
        ExpressionError
            A name or key that does not exist, or an operation that fails.
        """
        try:
            return copy.deepcopy(self._eval(self._tree, table, variables))
        except ExpressionError:
            raise
        except (TypeError, ValueError, ZeroDivisionError, OverflowError) as exc:
            raise ExpressionError(f"{self.where}: {exc}: {self.text!r}") from None

    def _eval(self, node: ast.AST, table: Mapping[str, Any], vs: Mapping[str, Any]) -> Any:
        ev = self._eval
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.Name):
            if node.id in vs:
                return vs[node.id]
            if node.id in table:
                return table[node.id]
            if node.id in ("True", "False"):
                return node.id == "True"
            raise ExpressionError(
                f"{self.where}: {node.id!r} is neither a variable nor a scenario key: "
                f"{self.text!r}"
            )
        if isinstance(node, ast.Attribute):
            base = ev(node.value, table, vs)
            if not isinstance(base, Mapping) or node.attr not in base:
                raise ExpressionError(
                    f"{self.where}: no key {node.attr!r} in {ast.unparse(node.value)}: "
                    f"{self.text!r}"
                )
            return base[node.attr]
        if isinstance(node, ast.Subscript):
            base = ev(node.value, table, vs)
            idx = ev(node.slice, table, vs)
            try:
                return base[idx]
            except (KeyError, IndexError, TypeError):
                raise ExpressionError(
                    f"{self.where}: no item {idx!r} in {ast.unparse(node.value)}: {self.text!r}"
                ) from None
        if isinstance(node, ast.BinOp):
            return _BINOPS[type(node.op)](ev(node.left, table, vs), ev(node.right, table, vs))
        if isinstance(node, ast.UnaryOp):
            v = ev(node.operand, table, vs)
            if isinstance(node.op, ast.Not):
                return not v
            if isinstance(node.op, ast.USub):
                return -v
            if isinstance(node.op, ast.UAdd):
                return +v
            raise ExpressionError(f"{self.where}: ~ is not allowed: {self.text!r}")
        if isinstance(node, ast.BoolOp):
            if isinstance(node.op, ast.And):
                out: Any = True
                for v in node.values:
                    out = ev(v, table, vs)
                    if not out:
                        return out
                return out
            out = False
            for v in node.values:
                out = ev(v, table, vs)
                if out:
                    return out
            return out
        if isinstance(node, ast.Compare):
            left = ev(node.left, table, vs)
            for op, comp in zip(node.ops, node.comparators, strict=True):
                right = ev(comp, table, vs)
                if not _CMPOPS[type(op)](left, right):
                    return False
                left = right
            return True
        if isinstance(node, ast.IfExp):
            return ev(node.body if ev(node.test, table, vs) else node.orelse, table, vs)
        if isinstance(node, (ast.List, ast.Tuple)):
            return [ev(e, table, vs) for e in node.elts]
        if isinstance(node, ast.Dict):
            out_d: dict[Any, Any] = {}
            for k, v in zip(node.keys, node.values, strict=True):
                if k is None:
                    raise ExpressionError(f"{self.where}: ** is not allowed: {self.text!r}")
                out_d[ev(k, table, vs)] = ev(v, table, vs)
            return out_d
        if isinstance(node, ast.Call):
            assert isinstance(node.func, ast.Name)  # checked in _check
            result = _FUNCS[node.func.id](*(ev(a, table, vs) for a in node.args))
            if isinstance(result, float) and not math.isfinite(result):
                raise ExpressionError(f"{self.where}: not a finite number: {self.text!r}")
            return result
        raise ExpressionError(  # pragma: no cover - _check rejects everything else
            f"{self.where}: {type(node).__name__} is not allowed: {self.text!r}"
        )
