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
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["Function", "c_header", "generate_module", "generate_modules"]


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


class _Powers:
    """``x*x`` for small integer powers, ``sqrt``, and floats as ``repr`` prints them."""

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
        if exp.is_Rational and exp.q == 2 and 3 <= abs(exp.p) <= 7:  # b**(n/2) = b*...*b*sqrt(b): no pow
            product = "*".join([b] * (abs(exp.p) // 2) + [f"sqrt({self._print(base)})"])
            return f"({product})" if exp.p > 0 else f"(1/({product}))"
        if exp.is_Rational and exp.q == 2:
            return f"({b}**{float(exp)!r})"
        return f"({b}**{self._print(exp)})"

    def _print_Rational(self, expr: sm.Rational) -> str:
        return repr(float(expr))

    def _print_Float(self, expr: sm.Float) -> str:
        return repr(float(expr))

    def _print_Integer(self, expr: sm.Integer) -> str:
        return repr(float(int(expr)))


class _Printer(_Powers, PythonCodePrinter):
    """Plain ``sin(x)``, ``x*x`` style printing, no module prefixes."""

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})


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


@dataclass
class _Prepared:
    """Parameter hoisting and common subexpressions, shared by the Python and the C output."""

    parameters: Sequence[sm.Symbol]
    bodies: list[tuple[Function, list[tuple[sm.Symbol, sm.Expr]], list[sm.Expr]]]
    const_syms: list[sm.Symbol]
    const_reps: list[tuple[sm.Symbol, sm.Expr]]
    const_red: list[sm.Expr]

    def used_constants(self, replacements: Sequence[tuple[sm.Symbol, sm.Expr]],
                       reduced: Sequence[sm.Expr]) -> list[tuple[sm.Symbol, int]]:
        """The constants a function body uses, with their index in ``k``, in index order."""
        index = {s: i for i, s in enumerate(self.const_syms)}
        used = set().union(*(e.free_symbols for _, e in replacements),
                           *(e.free_symbols for e in reduced)) & set(self.const_syms)
        return [(sym, index[sym]) for sym in sorted(used, key=lambda s: index[s])]


def _prepare(parameters: Sequence[sm.Symbol], functions: Sequence[Function]) -> _Prepared:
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
    return _Prepared(parameters, bodies, const_syms, const_reps, const_red)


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
    return _python_text(header, _prepare(parameters, functions))


def generate_modules(header: str, parameters: Sequence[sm.Symbol], functions: Sequence[Function],
                     c_prefix: str) -> tuple[str, str, str]:
    """The Python module, the C source and its header, of the same expressions (one elimination).

    The C functions are ``<c_prefix>_<name>(args..., const double *k, double *out)``
    and ``<c_prefix>_constants(const double *p, double *k)``; ``<C_PREFIX>_N_CONSTANTS``
    is the length of ``k``.
    """
    prepared = _prepare(parameters, functions)
    return (_python_text(header, prepared), _c_text(header, prepared, c_prefix),
            c_header(functions, len(prepared.const_syms), c_prefix))


def _python_text(header: str, prepared: _Prepared) -> str:
    printer = _Printer()
    parameters = prepared.parameters
    lines = [f'"""{header}', '"""', "# Generated by derivation/build_eom.py - do not edit.",
             "# ruff: noqa", "", "from math import cos, sin, sqrt", "",
             f"N_CONSTANTS = {len(prepared.const_syms)}", "", ""]
    lines.append("def constants(p):")
    lines.append('    """Parameter-only subexpressions: evaluate once per parameter set."""')
    lines.append("    " + ", ".join(str(s) for s in parameters) + ", = p")
    lines.extend(_body(prepared.const_reps, prepared.const_red, printer, "    "))
    lines += ["", ""]

    for fn, replacements, reduced in prepared.bodies:
        arg_names = [str(a) for a in fn.args]
        lines.append(f"def {fn.name}({', '.join([*arg_names, 'k'])}):")
        lines.append(textwrap.indent(f'"""{fn.doc}"""', "    "))
        for sym, i in prepared.used_constants(replacements, reduced):
            lines.append(f"    {sym} = k[{i}]")
        lines.extend(_body(replacements, reduced, printer, "    "))
        lines += ["", ""]
    return "\n".join(lines).rstrip() + "\n"


class _CPrinter(_Powers, C99CodePrinter):
    """C99 with the same powers and literals as the Python output."""

    def _print_Pow(self, expr: sm.Pow, rational: bool = False) -> str:
        text = super()._print_Pow(expr, rational)
        if "**" not in text:
            return text
        base, exp = expr.as_base_exp()  # the cases Python writes as b**e
        return f"pow({self._print(base)}, {self._print(exp)})"


def _c_body(replacements: Sequence[tuple[sm.Symbol, sm.Expr]], outputs: Sequence[sm.Expr],
            printer: _CPrinter) -> list[str]:
    lines = [f"    const double {sym} = {printer.doprint(rhs)};" for sym, rhs in replacements]
    lines += [f"    out[{i}] = {printer.doprint(o)};" for i, o in enumerate(outputs)]
    return lines


def _c_text(header: str, prepared: _Prepared, prefix: str) -> str:
    printer = _CPrinter()
    comment = "\n".join((" * " + line).rstrip() for line in header.splitlines())
    lines = ["/*", comment, " *", " * Generated by derivation/build_eom.py - do not edit.", " */",
             "#include <math.h>", "", f'#include "{prefix}_generated.h"', "", ""]
    lines.append(f"void {prefix}_constants(const double *p, double *out)")
    lines.append("{")
    lines += [f"    const double {s} = p[{i}];" for i, s in enumerate(prepared.parameters)]
    lines.extend(_c_body(prepared.const_reps, prepared.const_red, printer))
    lines += ["}", "", ""]
    for fn, replacements, reduced in prepared.bodies:
        args = [f"double {a}" for a in fn.args]
        lines.append(f"/* {fn.doc.splitlines()[0]} ({len(reduced)} values) */")
        lines.append(f"void {prefix}_{fn.name}({', '.join([*args, 'const double *k', 'double *out'])})")
        lines.append("{")
        for sym, i in prepared.used_constants(replacements, reduced):
            lines.append(f"    const double {sym} = k[{i}];")
        lines.extend(_c_body(replacements, reduced, printer))
        lines += ["}", "", ""]
    return "\n".join(lines).rstrip() + "\n"


def c_header(functions: Sequence[Function], n_constants: int, prefix: str) -> str:
    """The header declaring the generated C functions."""
    guard = f"{prefix.upper()}_GENERATED_H"
    lines = ["/* Generated by derivation/build_eom.py - do not edit. */", f"#ifndef {guard}",
             f"#define {guard}", "", f"#define {prefix.upper()}_N_CONSTANTS {n_constants}", "",
             f"void {prefix}_constants(const double *p, double *out);"]
    for fn in functions:
        args = [f"double {a}" for a in fn.args]
        lines.append(f"void {prefix}_{fn.name}({', '.join([*args, 'const double *k', 'double *out'])});")
    lines += ["", f"#endif /* {guard} */", ""]
    return "\n".join(lines)
