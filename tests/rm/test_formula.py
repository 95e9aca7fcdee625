"""Formulas: grammar and precedence, printing, evaluation, DNF, and parse errors."""

import builtins
import itertools
import random

import pytest

from rmgeco.rm.formula import (
    FALSE,
    TRUE,
    And,
    Const,
    Formula,
    FormulaError,
    Not,
    Or,
    Prop,
    can_hold_together,
    evaluate,
    parse,
    propositions,
    to_dnf,
)

a, b, c, d = Prop("a"), Prop("b"), Prop("c"), Prop("d")
PROPS = ("a", "b", "c", "d")
ASSIGNMENTS = [
    frozenset(p for p, bit in zip(PROPS, bits, strict=True) if bit)
    for bits in itertools.product([False, True], repeat=len(PROPS))
]


def test_and_binds_tighter_than_or():
    assert parse("a | b & c") == Or((a, And((b, c))))
    assert parse("a | b & c") == parse("a | (b & c)")
    assert parse("a & b | c") == Or((And((a, b)), c))
    assert parse("(a | b) & c") == And((Or((a, b)), c))


def test_not_binds_tightest():
    assert parse("!a & b") == And((Not(a), b))
    assert parse("!(a & b)") == Not(And((a, b)))
    assert parse("!!a") == Not(Not(a))
    assert parse("!a | !b & c") == Or((Not(a), And((Not(b), c))))


def test_parentheses_and_chains():
    assert parse("((a))") == a
    assert parse("a | b | c") == Or((a, b, c))
    assert parse("a & b & c") == And((a, b, c))
    assert parse("a | (b | c)") == Or((a, Or((b, c))))


def test_constants():
    assert parse("True") == TRUE == Const(True)
    assert parse("False") == FALSE
    assert parse("True & a") == And((TRUE, a))
    assert parse("!False") == Not(FALSE)
    assert parse("Truex") == Prop("Truex")  # a name that starts like a constant


def test_multi_character_names_and_whitespace():
    assert parse("has_key & at_door2") == And((Prop("has_key"), Prop("at_door2")))
    assert parse("_x|y_1") == Or((Prop("_x"), Prop("y_1")))
    assert parse("  a\t&\n !b  ") == parse("a&!b") == And((a, Not(b)))


@pytest.mark.parametrize(
    ("text", "printed"),
    [
        ("a&!b|c", "a & !b | c"),
        ("(a|b)&c", "(a | b) & c"),
        ("!(a|b)", "!(a | b)"),
        ("!!a", "!!a"),
        ("a | (b | c)", "a | (b | c)"),
        ("a & (b & c)", "a & (b & c)"),
        ("!(a & b) & !True", "!(a & b) & !True"),
        ("False", "False"),
    ],
)
def test_str_reparses_to_an_equal_formula(text: str, printed: str):
    formula = parse(text)
    assert str(formula) == printed
    assert parse(str(formula)) == formula


def test_evaluate_on_sets():
    formula = parse("a & !b | c")
    assert evaluate(formula, {"a"})
    assert not evaluate(formula, {"a", "b"})
    assert evaluate(formula, frozenset({"a", "b", "c"}))
    assert evaluate(formula, ["c"])  # any iterable of names
    assert not evaluate(formula, set())
    assert evaluate(TRUE, set()) and not evaluate(FALSE, {"a"})
    assert evaluate(parse("!!a"), {"a"})


def test_propositions_lists_mentioned_names():
    assert propositions(parse("a & !b | True")) == {"a", "b"}
    assert propositions(TRUE) == frozenset()


def _random_formula(rng: random.Random, depth: int) -> Formula:
    if depth == 0 or rng.random() < 0.2:
        leaves: list[Formula] = [*(Prop(p) for p in PROPS), TRUE, FALSE]
        return rng.choice(leaves)
    kind = rng.choice(["not", "and", "or"])
    if kind == "not":
        return Not(_random_formula(rng, depth - 1))
    operands = tuple(_random_formula(rng, depth - 1) for _ in range(rng.randint(2, 3)))
    return And(operands) if kind == "and" else Or(operands)


def _term_holds(term: tuple[frozenset[str], frozenset[str]], true_props: frozenset[str]) -> bool:
    return term[0] <= true_props and not (term[1] & true_props)


def test_dnf_agrees_with_evaluate_on_random_formulas():
    rng = random.Random(1234)
    for _ in range(300):
        formula = _random_formula(rng, depth=4)
        terms = to_dnf(formula)
        for true_props in ASSIGNMENTS:
            assert evaluate(formula, true_props) == any(_term_holds(t, true_props) for t in terms)
        assert all(not (pos & neg) for pos, neg in terms)  # no contradictory term
        assert parse(str(formula)) == formula  # printing is exact on any formula tree


def test_dnf_special_cases():
    empty: frozenset[str] = frozenset()
    assert to_dnf(TRUE) == [(empty, empty)]
    assert to_dnf(FALSE) == []
    assert to_dnf(parse("a & !a")) == []
    assert to_dnf(parse("a | a & b")) == [(frozenset({"a"}), empty)]  # absorbed
    assert to_dnf(parse("!(a | b)")) == [(empty, frozenset({"a", "b"}))]
    assert to_dnf(parse("(a | b) & c")) == [
        (frozenset({"a", "c"}), empty),
        (frozenset({"b", "c"}), empty),
    ]


def test_can_hold_together():
    assert not can_hold_together(parse("a"), parse("!a"))
    assert can_hold_together(parse("a"), parse("b"))
    assert can_hold_together(parse("a & b"), parse("!b | c"))
    assert not can_hold_together(parse("a & b"), parse("!b & c"))
    assert not can_hold_together(FALSE, TRUE)


@pytest.mark.parametrize(
    ("text", "position", "problem"),
    [
        ("a &", 3, "formula ends where a proposition was expected"),
        ("(a", 2, "missing ')'"),
        ("a b", 2, "unexpected 'b'"),
        ("#", 0, "unexpected character '#'"),
        ("", 0, "empty formula"),
        ("   ", 0, "empty formula"),
        ("a | )", 4, "unexpected ')', expected a proposition"),
        ("!", 1, "formula ends where a proposition was expected"),
        ("a && b", 3, "unexpected '&', expected a proposition"),
        ("a | b)", 5, "unexpected ')'"),
        ("a + b", 2, "unexpected character '+'"),
        ("__import__('os')", 11, 'unexpected character "\'"'),
    ],
)
def test_parse_errors_give_positions(text: str, position: int, problem: str):
    with pytest.raises(FormulaError) as caught:
        parse(text)
    assert (caught.value.position, caught.value.problem) == (position, problem)
    assert f"at position {position}" in str(caught.value)
    assert "\n  " + " " * position + "^" in str(caught.value)  # the pointer under the problem


def test_parse_never_evaluates_python(monkeypatch: pytest.MonkeyPatch):
    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("eval or exec was called")

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    assert parse("a & !(b | c)") == And((a, Not(Or((b, c)))))
    with pytest.raises(FormulaError):
        parse("__import__('os').system('true')")
    with pytest.raises(FormulaError):
        parse("a.b")
