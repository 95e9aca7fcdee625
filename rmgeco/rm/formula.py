"""Propositional formulas over named propositions: parse, evaluate, DNF. No ``eval``.

Syntax: names (letters, digits and ``_``, not starting with a digit), ``True``, ``False``,
``!`` (not), ``&`` (and), ``|`` (or) and parentheses; ``!`` binds tightest, then ``&``, then
``|``. Whitespace is ignored.

Limits, so that any text is parsed, and a formula's DNF checked, in time and stack bounded
by its length (a :class:`FormulaError` says which limit was hit):

- :data:`MAX_FORMULA_DEPTH`: ``(`` and ``!`` may nest this deep (the parser recurses on them);
- :data:`MAX_DNF_TERMS`: the readers and the machines' determinism check refuse a formula
  whose DNF expansion (:func:`to_dnf` with ``max_terms``) needs more terms than this at any
  step (the DNF grows exponentially: 14 conjoined two-way disjunctions have 2**14 terms).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

# A DNF term: (propositions that must hold, propositions that must not).
Term = tuple[frozenset[str], frozenset[str]]

MAX_FORMULA_DEPTH = 50
MAX_DNF_TERMS = 256
_SHOWN = 60  # characters of a long formula shown either side of the problem


class FormulaError(ValueError):
    """A formula that does not parse or is too large; ``position`` is the 0-based character
    index of the problem (None when it is the whole formula). Long formulas are shown cut
    around the problem."""

    def __init__(self, text: str, position: int | None, problem: str) -> None:
        start = max(0, (position or 0) - _SHOWN)
        prefix = "..." if start else ""
        suffix = "..." if len(text) > (position or 0) + _SHOWN else ""
        shown = prefix + text[start : (position or 0) + _SHOWN] + suffix
        if position is None:
            message = f"{problem}:\n  {shown}"
        else:
            pointer = " " * (len(prefix) + position - start) + "^"
            message = f"{problem} at position {position}:\n  {shown}\n  {pointer}"
        super().__init__(message)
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
_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op>[!&|()])|(?P<end>\Z))")


def _tokens(text: str) -> list[tuple[str, int]]:
    tokens: list[tuple[str, int]] = []
    position = 0
    while True:
        match = _TOKEN.match(text, position)
        if match is None:
            start = len(text) - len(text[position:].lstrip())
            raise FormulaError(text, start, f"unexpected character {text[start]!r}")
        if match.lastgroup == "end":
            return tokens
        value = match.group("name") or match.group("op")
        tokens.append((value, match.start(match.lastgroup or 0)))
        position = match.end()


class _Parser:
    def __init__(self, text: str) -> None:
        self.text, self.tokens, self.index, self.depth = text, _tokens(text), 0, 0

    def enter(self) -> None:
        """One more level of ``(`` or ``!``; refused past MAX_FORMULA_DEPTH before recursing."""
        self.depth += 1
        if self.depth > MAX_FORMULA_DEPTH:
            raise FormulaError(
                self.text,
                self.where(),
                f"'(' and '!' nest deeper than MAX_FORMULA_DEPTH = {MAX_FORMULA_DEPTH}",
            )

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
            self.enter()
            self.take()
            operand = self.unary()
            self.depth -= 1
            return Not(operand)
        return self.atom()

    def atom(self) -> Formula:
        token, position = self.peek(), self.where()
        if token is None:
            raise FormulaError(self.text, position, "formula ends where a proposition was expected")
        if token == "(":
            self.enter()
            self.take()
            inner = self.disjunction()
            if self.peek() != ")":
                raise FormulaError(self.text, self.where(), "missing ')'")
            self.take()
            self.depth -= 1
            return inner
        if token in {")", "&", "|"}:
            raise FormulaError(self.text, position, f"unexpected {token!r}, expected a proposition")
        self.take()
        return Const(token == "True") if token in {"True", "False"} else Prop(token)


def parse(text: str) -> Formula:
    """Parse a formula; raises :class:`FormulaError` with the position of the problem
    (also where ``(`` and ``!`` nest deeper than :data:`MAX_FORMULA_DEPTH`)."""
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


def to_dnf(formula: Formula, max_terms: int | None = None) -> list[Term]:
    """Disjunctive normal form: a list of terms (no terms = False; one empty term = True).

    Contradictory terms (p and !p) are dropped, as are duplicates and terms implied by a
    smaller one. With ``max_terms`` (the readers and the determinism check pass
    :data:`MAX_DNF_TERMS`), raises :class:`FormulaError` when a step of the expansion would
    need more terms than that, so that the work is bounded by the formula's size; without,
    the expansion can take time exponential in it."""
    names = sorted(propositions(formula))
    bits = {name: 1 << i for i, name in enumerate(names)}
    terms = _Expansion(formula, bits, max_terms).dnf(formula, positive=True)

    def named(mask: int) -> frozenset[str]:
        return frozenset(n for n in names if mask & bits[n])

    out = [(named(pos), named(neg)) for pos, neg in terms]
    return sorted(out, key=lambda t: (len(t[0]) + len(t[1]), sorted(t[0]), sorted(t[1])))


# Inside the expansion a term is a pair of bit masks (true, false) over the sorted
# propositions: unions, subset tests and contradiction tests are then single int operations.
_Bits = tuple[int, int]


class _Expansion:
    def __init__(self, formula: Formula, bits: dict[str, int], max_terms: int | None) -> None:
        self.formula, self.bits, self.max_terms = formula, bits, max_terms

    def check(self, size: int) -> None:
        if self.max_terms is not None and size > self.max_terms:
            limit = "MAX_DNF_TERMS = " if self.max_terms == MAX_DNF_TERMS else ""
            raise FormulaError(
                str(self.formula),
                None,
                f"the disjunctive normal form needs more than {limit}{self.max_terms} terms",
            )

    def dnf(self, formula: Formula, positive: bool) -> list[_Bits]:
        """Minimal consistent terms (minimising at every step gives the same minimal set as
        minimising once at the end, and keeps every step small)."""
        match formula:
            case Const(value):
                return [(0, 0)] if value == positive else []
            case Prop(name):
                return [(self.bits[name], 0)] if positive else [(0, self.bits[name])]
            case Not(operand):
                return self.dnf(operand, not positive)
            case And(operands) | Or(operands):
                parts = [self.dnf(o, positive) for o in operands]
                if isinstance(formula, And) != positive:  # a disjunction
                    union = list({t for part in parts for t in part})
                    self.check(len(union))
                    return _minimal(union)
                product: list[_Bits] = [(0, 0)]
                for part in sorted(parts, key=len):
                    self.check(len(product) * len(part))
                    merged = {(a[0] | b[0], a[1] | b[1]) for a in product for b in part}
                    product = _minimal([t for t in merged if not t[0] & t[1]])
                return product
        raise TypeError(f"not a formula: {formula!r}")


def _minimal(terms: list[_Bits]) -> list[_Bits]:
    """The terms no other term implies (no smaller term's literals are a subset of them)."""
    kept: list[tuple[int, int]] = []
    for pos, neg in sorted(terms, key=lambda t: t[0].bit_count() + t[1].bit_count()):
        if not any(p & pos == p and n & neg == n for p, n in kept):
            kept.append((pos, neg))
    return kept


def terms_overlap(first: list[Term], second: list[Term]) -> bool:
    """Whether a term of ``first`` and a term of ``second`` can hold together."""
    return any(not ((a[0] | b[0]) & (a[1] | b[1])) for a in first for b in second)


def can_hold_together(first: Formula, second: Formula, max_terms: int | None = None) -> bool:
    """Whether some assignment makes both formulas true (``max_terms`` as in :func:`to_dnf`)."""
    return terms_overlap(to_dnf(first, max_terms), to_dnf(second, max_terms))
