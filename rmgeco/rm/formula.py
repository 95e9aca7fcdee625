"""Propositional formulas over named propositions: parse, evaluate, DNF. No ``eval``.

Syntax: names (letters, digits and ``_``, not starting with a digit), ``True``, ``False``,
``!`` (not), ``&`` (and), ``|`` (or) and parentheses; ``!`` binds tightest, then ``&``, then
``|``. Whitespace is ignored.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

# A DNF term: (propositions that must hold, propositions that must not).
Term = tuple[frozenset[str], frozenset[str]]


class FormulaError(ValueError):
    """A formula that does not parse; ``position`` is the 0-based character index."""

    def __init__(self, text: str, position: int, problem: str) -> None:
        pointer = " " * position + "^"
        super().__init__(f"{problem} at position {position}:\n  {text}\n  {pointer}")
        self.text, self.position, self.problem = text, position, problem


@dataclass(frozen=True)
class Const:
    value: bool

    def __str__(self) -> str:
        return "True" if self.value else "False"


@dataclass(frozen=True)
class Prop:
    name: str

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class Not:
    operand: Formula

    def __str__(self) -> str:
        inner = str(self.operand)
        return f"!{inner}" if isinstance(self.operand, Const | Prop | Not) else f"!({inner})"


@dataclass(frozen=True)
class And:
    operands: tuple[Formula, ...]

    def __str__(self) -> str:
        # Nested And/Or keep their parentheses, so that str() re-parses to an equal formula.
        return " & ".join(f"({o})" if isinstance(o, And | Or) else str(o) for o in self.operands)


@dataclass(frozen=True)
class Or:
    operands: tuple[Formula, ...]

    def __str__(self) -> str:
        return " | ".join(f"({o})" if isinstance(o, Or) else str(o) for o in self.operands)


Formula = Const | Prop | Not | And | Or
TRUE, FALSE = Const(True), Const(False)
_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op>[!&|()]))")


def _tokens(text: str) -> list[tuple[str, int]]:
    tokens, position = [], 0
    while position < len(text):
        if text[position:].strip() == "":
            break
        match = _TOKEN.match(text, position)
        if match is None:
            start = len(text) - len(text[position:].lstrip())
            raise FormulaError(text, start, f"unexpected character {text[start]!r}")
        value = match.group("name") or match.group("op")
        tokens.append((value, match.start(match.lastgroup or 0)))
        position = match.end()
    return tokens


class _Parser:
    def __init__(self, text: str) -> None:
        self.text, self.tokens, self.index = text, _tokens(text), 0

    def peek(self) -> str | None:
        return self.tokens[self.index][0] if self.index < len(self.tokens) else None

    def where(self) -> int:
        return self.tokens[self.index][1] if self.index < len(self.tokens) else len(self.text)

    def take(self) -> str:
        token = self.tokens[self.index][0]
        self.index += 1
        return token

    def parse(self) -> Formula:
        if not self.tokens:
            raise FormulaError(self.text, 0, "empty formula")
        formula = self.disjunction()
        if self.peek() is not None:
            raise FormulaError(self.text, self.where(), f"unexpected {self.peek()!r}")
        return formula

    def disjunction(self) -> Formula:
        operands = [self.conjunction()]
        while self.peek() == "|":
            self.take()
            operands.append(self.conjunction())
        return operands[0] if len(operands) == 1 else Or(tuple(operands))

    def conjunction(self) -> Formula:
        operands = [self.unary()]
        while self.peek() == "&":
            self.take()
            operands.append(self.unary())
        return operands[0] if len(operands) == 1 else And(tuple(operands))

    def unary(self) -> Formula:
        if self.peek() == "!":
            self.take()
            return Not(self.unary())
        return self.atom()

    def atom(self) -> Formula:
        token, position = self.peek(), self.where()
        if token is None:
            raise FormulaError(self.text, position, "formula ends where a proposition was expected")
        if token == "(":
            self.take()
            inner = self.disjunction()
            if self.peek() != ")":
                raise FormulaError(self.text, self.where(), "missing ')'")
            self.take()
            return inner
        if token in {")", "&", "|"}:
            raise FormulaError(self.text, position, f"unexpected {token!r}, expected a proposition")
        self.take()
        return Const(token == "True") if token in {"True", "False"} else Prop(token)


def parse(text: str) -> Formula:
    """Parse a formula; raises :class:`FormulaError` with the position of the problem."""
    return _Parser(text).parse()


def evaluate(formula: Formula, true_props: Iterable[str]) -> bool:
    """Whether the formula holds when exactly ``true_props`` are true."""
    props = true_props if isinstance(true_props, set | frozenset) else set(true_props)
    match formula:
        case Const(value):
            return value
        case Prop(name):
            return name in props
        case Not(operand):
            return not evaluate(operand, props)
        case And(operands):
            return all(evaluate(o, props) for o in operands)
        case Or(operands):
            return any(evaluate(o, props) for o in operands)
    raise TypeError(f"not a formula: {formula!r}")


def propositions(formula: Formula) -> frozenset[str]:
    """Every proposition name the formula mentions."""
    match formula:
        case Prop(name):
            return frozenset({name})
        case Not(operand):
            return propositions(operand)
        case And(operands) | Or(operands):
            return frozenset().union(*(propositions(o) for o in operands))
    return frozenset()


def to_dnf(formula: Formula) -> list[Term]:
    """Disjunctive normal form: a list of terms (no terms = False; one empty term = True).

    Contradictory terms (p and !p) are dropped, as are duplicates and terms implied by a
    smaller one."""
    terms = _dnf(formula, positive=True)
    consistent = {t for t in terms if not (t[0] & t[1])}
    minimal = [
        t
        for t in consistent
        if not any(o != t and o[0] <= t[0] and o[1] <= t[1] for o in consistent)
    ]
    return sorted(minimal, key=lambda t: (len(t[0]) + len(t[1]), sorted(t[0]), sorted(t[1])))


def _dnf(formula: Formula, positive: bool) -> list[Term]:
    empty: frozenset[str] = frozenset()
    match formula:
        case Const(value):
            return [(empty, empty)] if value == positive else []
        case Prop(name):
            return [(frozenset({name}), empty)] if positive else [(empty, frozenset({name}))]
        case Not(operand):
            return _dnf(operand, not positive)
        case And(operands) | Or(operands):
            conjunctive = isinstance(formula, And) == positive
            parts = [_dnf(o, positive) for o in operands]
            if not conjunctive:
                return [t for part in parts for t in part]
            product: list[Term] = [(empty, empty)]
            for part in parts:
                product = [(a[0] | b[0], a[1] | b[1]) for a in product for b in part]
            return product
    raise TypeError(f"not a formula: {formula!r}")


def can_hold_together(first: Formula, second: Formula) -> bool:
    """Whether some assignment makes both formulas true."""
    return any(not ((a[0] | b[0]) & (a[1] | b[1])) for a in to_dnf(first) for b in to_dnf(second))
