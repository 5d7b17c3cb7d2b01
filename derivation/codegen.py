"""Turn symbolic expressions into a plain-float Python module.

Each generated function evaluates a list of expressions after common
subexpression elimination.  Arithmetic that involves only parameters is
hoisted into one ``constants(p)`` function, evaluated once per parameter set,
so that the per-call functions take the tuple it returns (``k``) instead of
the raw parameters.

The generated code calls ``sin``, ``cos`` and ``sqrt`` as module globals
imported from :mod:`math`.  Rebinding those three names (to :mod:`cmath`'s) in
a second copy of the module gives a complex-capable evaluation, which
``bicycle.linear`` uses for complex-step differentiation.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sm
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["Function", "generate_module"]


@dataclass
class Function:
    """A function to generate.

    Parameters
    ----------
    name : str
        Python name of the function.
    args : sequence of sympy.Symbol
        Positional arguments other than the constants tuple ``k``.
    outputs : sequence of sympy.Expr
        Expressions returned, as a flat tuple, in this order.
    doc : str
        Docstring of the generated function.
    """

    name: str
    args: Sequence[sm.Symbol]
    outputs: Sequence[sm.Expr]
    doc: str


class _Printer(PythonCodePrinter):
    """Plain ``sin(x)``, ``x*x`` style printing, no module prefixes."""

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})

    def _print_Pow(self, expr: sm.Pow, rational: bool = False) -> str:  # noqa: ARG002
        base, exp = expr.as_base_exp()
        b = self.parenthesize(base, 100)  # always parenthesize compound bases
        if exp == sm.S.Half:
            return f"sqrt({self._print(base)})"
        if exp == -sm.S.Half:
            return f"(1/sqrt({self._print(base)}))"
        if exp.is_Integer:
            n = int(exp)
            if n == -1:
                return f"(1/{b})"
            if 2 <= n <= 4:
                return "(" + "*".join([b] * n) + ")"
            if -4 <= n <= -2:
                return "(1/(" + "*".join([b] * -n) + "))"
        if exp.is_Rational and exp.q == 2:
            return f"({b}**{float(exp)!r})"
        return f"({b}**{self._print(exp)})"

    def _print_Rational(self, expr: sm.Rational) -> str:
        return repr(float(expr))

    def _print_Float(self, expr: sm.Float) -> str:
        return repr(float(expr))

    def _print_Integer(self, expr: sm.Integer) -> str:
        return repr(float(int(expr)))


class _Hoister:
    """Replace parameter-only subexpressions by constant symbols ``k[i]``."""

    def __init__(self, parameters: Sequence[sm.Symbol]) -> None:
        self.parameters = set(parameters)
        self.constants: dict[sm.Expr, sm.Symbol] = {}
        self.order: list[tuple[sm.Symbol, sm.Expr]] = []

    def _is_constant(self, expr: sm.Expr) -> bool:
        return bool(expr.free_symbols) and expr.free_symbols <= self.parameters

    def _symbol(self, expr: sm.Expr) -> sm.Expr:
        if expr.is_Number:
            return expr
        if expr not in self.constants:
            sym = sm.Symbol(f"k_{len(self.order)}")
            self.constants[expr] = sym
            self.order.append((sym, expr))
        return self.constants[expr]

    def __call__(self, expr: sm.Expr) -> sm.Expr:
        if expr in self.parameters:
            return self._symbol(expr)
        if expr.is_Atom:
            return expr
        if self._is_constant(expr):
            return self._symbol(expr)
        if isinstance(expr, (sm.Add, sm.Mul)):
            const = [a for a in expr.args if self._is_constant(a) or a.is_Number]
            rest = [self(a) for a in expr.args if not (self._is_constant(a) or a.is_Number)]
            if len(const) >= 1:
                folded = self._symbol(expr.func(*const))
                return expr.func(folded, *rest, evaluate=False)
            return expr.func(*rest, evaluate=False)
        return expr.func(*[self(a) for a in expr.args])


def _body(replacements: Sequence[tuple[sm.Symbol, sm.Expr]], outputs: Sequence[sm.Expr],
          printer: _Printer, indent: str) -> list[str]:
    lines = [f"{indent}{printer.doprint(rhs, sym)}" for sym, rhs in replacements]
    outs = ", ".join(printer.doprint(o) for o in outputs)
    lines.append(f"{indent}return ({outs},)")
    return lines


def generate_module(header: str, parameters: Sequence[sm.Symbol],
                    functions: Sequence[Function]) -> str:
    """Return the source text of a generated module.

    Parameters
    ----------
    header : str
        Text of the module docstring (after the "do not edit" line).
    parameters : sequence of sympy.Symbol
        Parameters, in the order ``constants`` takes them.
    functions : sequence of Function
        The functions to generate.
    """
    printer = _Printer()
    hoist = _Hoister(parameters)
    bodies = []
    for fn in functions:
        outputs = [hoist(sm.sympify(o)) for o in fn.outputs]
        replacements, reduced = sm.cse(outputs, symbols=sm.numbered_symbols("x"),
                                       order="canonical")
        bodies.append((fn, replacements, reduced))

    # the constants, themselves with common subexpressions eliminated
    const_syms = [s for s, _ in hoist.order]
    const_reps, const_red = sm.cse([e for _, e in hoist.order],
                                   symbols=sm.numbered_symbols("c"), order="canonical")
    index = {s: i for i, s in enumerate(const_syms)}

    lines = [f'"""{header}', '"""', "# Generated by derivation/build_eom.py - do not edit.",
             "# ruff: noqa", "", "from math import cos, sin, sqrt", "",
             f"N_CONSTANTS = {len(const_syms)}", "", ""]
    lines.append("def constants(p):")
    lines.append('    """Parameter-only subexpressions: evaluate once per parameter set."""')
    lines.append("    " + ", ".join(str(s) for s in parameters) + ", = p")
    lines.extend(_body(const_reps, const_red, printer, "    "))
    lines += ["", ""]

    for fn, replacements, reduced in bodies:
        arg_names = [str(a) for a in fn.args]
        lines.append(f"def {fn.name}({', '.join([*arg_names, 'k'])}):")
        lines.append(textwrap.indent(f'"""{fn.doc}"""', "    "))
        used = set().union(*(e.free_symbols for _, e in replacements),
                           *(e.free_symbols for e in reduced)) & set(const_syms)
        for sym in sorted(used, key=lambda s: index[s]):
            lines.append(f"    {sym} = k[{index[sym]}]")
        lines.extend(_body(replacements, reduced, printer, "    "))
        lines += ["", ""]
    return "\n".join(lines).rstrip() + "\n"
