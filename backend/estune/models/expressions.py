"""A small, safe expression language for user model files, parsed straight into CasADi SX.

Nothing here calls ``eval`` or Python's ``ast``: an own tokenizer and a recursive-descent parser
accept only numbers, the names the caller declares, arithmetic, comparisons and a fixed list of
functions, so a model file can never reach Python objects (``__class__``, ``x.y``, imports).

Grammar (lowest precedence first)::

    expr    := or
    or      := and ('||' and)*
    and     := cmp ('&&' cmp)*
    cmp     := sum (('<' | '<=' | '>' | '>=' | '==' | '!=') sum)?
    sum     := term (('+' | '-') term)*
    term    := unary (('*' | '/') unary)*
    unary   := ('-' | '+') unary | power
    power   := atom (('^' | '**') unary)?          right-associative: 2^3^2 = 2^9, -x^2 = -(x^2)
    atom    := NUMBER | NAME | NAME '(' expr (',' expr)* ')' | '(' expr ')'

Comparisons and ``&&``/``||`` give 1 or 0; they are meant for ``if_else(cond, a, b)``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca

#: longest accepted expression (characters) and deepest nesting (parentheses, calls, unary signs)
MAX_LENGTH = 4000
MAX_DEPTH = 100

#: the only callable names: name -> (number of arguments, CasADi implementation)
FUNCTIONS: dict[str, tuple[int, Callable[..., Any]]] = {
    "sin": (1, ca.sin), "cos": (1, ca.cos), "tan": (1, ca.tan), "exp": (1, ca.exp),
    "log": (1, ca.log), "sqrt": (1, ca.sqrt), "tanh": (1, ca.tanh), "atan": (1, ca.atan),
    "atan2": (2, ca.atan2), "abs": (1, ca.fabs), "min": (2, ca.fmin), "max": (2, ca.fmax),
    "sign": (1, ca.sign), "if_else": (3, ca.if_else),
}
#: names with a fixed meaning that a model may not declare
CONSTANTS: dict[str, float] = {"pi": math.pi}
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS)

_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>\*\*|<=|>=|==|!=|&&|\|\||[-+*/^(),<>])
""", re.VERBOSE)

_COMPARE: dict[str, Callable[[Any, Any], Any]] = {
    "<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b,
}


class ExpressionError(ValueError):
    """A rejected expression: ``message`` names the offending ``symbol`` at ``position``
    (0-based character offset) of ``expression``."""

    def __init__(self, expression: str, position: int, symbol: str, message: str) -> None:
        self.expression, self.position, self.symbol, self.reason = (expression, position,
                                                                    symbol, message)
        shown = expression if len(expression) <= 120 else expression[:117] + "..."
        super().__init__(f"{message} (symbol {symbol!r} at position {position} of "
                         f"{shown!r})")


@dataclass(frozen=True)
class Token:
    kind: str  # "number" | "name" | "op" | "end"
    text: str
    pos: int


def tokenize(expression: str) -> list[Token]:
    """Split ``expression`` into tokens; anything outside the grammar is an error naming it."""
    if len(expression) > MAX_LENGTH:
        raise ExpressionError(expression[:40], MAX_LENGTH, expression[MAX_LENGTH:MAX_LENGTH + 1],
                              f"expression longer than {MAX_LENGTH} characters "
                              f"({len(expression)})")
    out: list[Token] = []
    pos = 0
    while pos < len(expression):
        m = _TOKEN.match(expression, pos)
        if m is None:
            ch = expression[pos]
            why = ("attribute access is not allowed" if ch == "."
                   else f"character {ch!r} is not part of the expression language")
            raise ExpressionError(expression, pos, ch, why)
        kind = m.lastgroup or ""
        if kind != "space":
            out.append(Token(kind, m.group(), pos))
        pos = m.end()
    out.append(Token("end", "", len(expression)))
    return out


class _Parser:
    def __init__(self, expression: str, names: Mapping[str, Any]) -> None:
        self.src = expression
        self.names = names
        self.toks = tokenize(expression)
        self.i = 0
        self.depth = 0

    # ---- helpers ------------------------------------------------------------------------
    def peek(self) -> Token:
        return self.toks[self.i]

    def take(self) -> Token:
        tok = self.toks[self.i]
        self.i += 1
        return tok

    def fail(self, tok: Token, message: str) -> ExpressionError:
        return ExpressionError(self.src, tok.pos, tok.text or "end of expression", message)

    def expect(self, text: str) -> Token:
        tok = self.take()
        if tok.text != text or tok.kind != "op":
            raise self.fail(tok, f"expected {text!r}")
        return tok

    def enter(self, tok: Token) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.fail(tok, f"expression nested deeper than {MAX_DEPTH} levels")

    # ---- grammar ------------------------------------------------------------------------
    def parse(self) -> Any:
        value = self.expr()
        tok = self.peek()
        if tok.kind != "end":
            raise self.fail(tok, "unexpected symbol after a complete expression")
        return value

    def expr(self) -> Any:
        value = self.conj()
        while self.peek().text == "||":
            self.take()
            value = ca.logic_or(value, self.conj())
        return value

    def conj(self) -> Any:
        value = self.compare()
        while self.peek().text == "&&":
            self.take()
            value = ca.logic_and(value, self.compare())
        return value

    def compare(self) -> Any:
        value = self.sum()
        tok = self.peek()
        if tok.kind == "op" and tok.text in _COMPARE:
            self.take()
            value = _COMPARE[tok.text](value, self.sum())
            nxt = self.peek()
            if nxt.kind == "op" and nxt.text in _COMPARE:
                raise self.fail(nxt, "chained comparisons are ambiguous; use && between them")
        return value

    def sum(self) -> Any:
        value = self.term()
        while self.peek().text in ("+", "-") and self.peek().kind == "op":
            op = self.take().text
            rhs = self.term()
            value = value + rhs if op == "+" else value - rhs
        return value

    def term(self) -> Any:
        value = self.unary()
        while self.peek().text in ("*", "/") and self.peek().kind == "op":
            op = self.take().text
            rhs = self.unary()
            value = value * rhs if op == "*" else value / rhs
        return value

    def unary(self) -> Any:
        tok = self.peek()
        if tok.kind == "op" and tok.text in ("-", "+"):
            self.take()
            self.enter(tok)
            operand = self.unary()
            self.depth -= 1
            return -operand if tok.text == "-" else operand
        return self.power()

    def power(self) -> Any:
        base = self.atom()
        tok = self.peek()
        if tok.kind == "op" and tok.text in ("^", "**"):
            self.take()
            self.enter(tok)
            exponent = self.unary()  # right-associative, and 2^-1 is allowed
            self.depth -= 1
            return base ** exponent
        return base

    def atom(self) -> Any:
        tok = self.take()
        if tok.kind == "number":
            value = float(tok.text)
            if not math.isfinite(value):
                raise self.fail(tok, "number out of range")
            # an SX constant, so that constant arithmetic follows CasADi (1/0 = inf, (-8)^(1/3)
            # = nan), never Python's (ZeroDivisionError, complex numbers)
            return ca.SX(value)
        if tok.kind == "name":
            if self.peek().text == "(" and self.peek().kind == "op":
                return self.call(tok)
            if tok.text.startswith("__"):
                raise self.fail(tok, "names starting with '__' are not allowed")
            if tok.text in self.names:
                return self.names[tok.text]
            if tok.text in CONSTANTS:
                return ca.SX(CONSTANTS[tok.text])
            if tok.text in FUNCTIONS:
                raise self.fail(tok, f"function {tok.text!r} needs arguments in parentheses")
            known = ", ".join(sorted(self.names)) or "none"
            raise self.fail(tok, f"unknown name {tok.text!r} (declared names: {known})")
        if tok.kind == "op" and tok.text == "(":
            self.enter(tok)
            value = self.expr()
            self.expect(")")
            self.depth -= 1
            return value
        if tok.kind == "end":
            raise self.fail(tok, "expression ends too early")
        raise self.fail(tok, f"unexpected symbol {tok.text!r}")

    def call(self, name: Token) -> Any:
        if name.text not in FUNCTIONS:
            allowed = ", ".join(sorted(FUNCTIONS))
            raise self.fail(name, f"{name.text!r} is not an allowed function (allowed: "
                                  f"{allowed})")
        arity, fn = FUNCTIONS[name.text]
        open_tok = self.expect("(")
        self.enter(open_tok)
        args = [self.expr()]
        while self.peek().text == "," and self.peek().kind == "op":
            self.take()
            args.append(self.expr())
        self.expect(")")
        self.depth -= 1
        if len(args) != arity:
            raise self.fail(name, f"{name.text}() takes {arity} argument"
                                  f"{'s' if arity > 1 else ''}, got {len(args)}")
        return fn(*[a if isinstance(a, ca.SX) else ca.SX(a) for a in args])


def parse(expression: str, names: Mapping[str, Any]) -> ca.SX:
    """The CasADi SX of ``expression`` over ``names`` (name -> SX scalar or float)."""
    if not isinstance(expression, str):
        raise ExpressionError(str(expression), 0, str(expression), "expression must be text")
    if not expression.strip():
        raise ExpressionError(expression, 0, "", "empty expression")
    value = _Parser(expression, names).parse()
    return value if isinstance(value, ca.SX) else ca.SX(value)  # a bare float name


def names_in(expression: str) -> set[str]:
    """The non-function names an expression uses (for messages and dependency checks)."""
    toks = tokenize(expression)
    return {t.text for k, t in enumerate(toks) if t.kind == "name"
            and not (toks[k + 1].text == "(" and t.text in FUNCTIONS)}
