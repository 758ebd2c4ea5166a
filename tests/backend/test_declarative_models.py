"""User model files: the safe expression parser and the declaration format (no compiling)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml
from estune.models import expressions
from estune.models.declarative import MAX_BYTES, ModelFileError, check, declare
from estune.models.expressions import ExpressionError, parse

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "models" / "mass_spring.yaml"


def _value(expr: str, **values: float) -> float:
    syms = {n: ca.SX.sym(n) for n in values}
    f = ca.Function("f", list(syms.values()), [parse(expr, syms)])
    return float(f(*values.values())) if values else float(ca.evalf(parse(expr, {})))


# ---- expressions ----------------------------------------------------------------------------
@pytest.mark.parametrize(("expr", "expected"), [
    ("1 + 2 * 3", 7.0), ("(1 + 2) * 3", 9.0), ("2 ^ 3 ^ 2", 512.0), ("2 ** 3", 8.0),
    ("-2 ^ 2", -4.0), ("2 ^ -1", 0.5), ("1e-5 * 1e5", 1.0), ("1.5e+2", 150.0), (".5", 0.5),
    ("7 - 2 - 1", 4.0), ("8 / 2 / 2", 2.0), ("--3", 3.0), ("atan2(1, 1) * 4", math.pi),
    ("min(3, 4) + max(3, 4)", 7.0), ("abs(-2) + sign(-5)", 1.0), ("sqrt(16) + exp(0)", 5.0),
    ("log(1) + tanh(0) + atan(0) + tan(0) + sin(0) + cos(0)", 1.0), ("pi", math.pi),
    ("if_else(1 < 2, 10, 20)", 10.0), ("if_else(3 <= 2 || 1 != 1, 10, 20)", 20.0),
    ("if_else(2 >= 2 && 2 == 2, 1, 0)", 1.0), ("1 > 2", 0.0),
])
def test_expressions_evaluate_as_written(expr: str, expected: float) -> None:
    assert _value(expr) == pytest.approx(expected, rel=1e-15)


def test_expressions_use_declared_names() -> None:
    assert _value("(F - c*v - k*x)/m", F=1.0, c=0.5, v=2.0, k=100.0, x=0.01, m=2.0) == \
        pytest.approx((1.0 - 1.0 - 1.0) / 2.0)
    assert expressions.names_in("sin(x) + k*if_else(v > 0, v, 0)") == {"x", "k", "v"}


@pytest.mark.parametrize(("expr", "symbol", "needle"), [
    ("__class__", "__class__", "'__'"),
    ("x.__class__", ".", "attribute access"),
    ("x.real", ".", "attribute access"),
    ("__import__(x)", "__import__", "not an allowed function"),
    ("__import__('os')", "'", "not part of the expression language"),
    ("eval(x)", "eval", "not an allowed function"),
    ("open(x)", "open", "not an allowed function"),
    ("sinh(x)", "sinh", "not an allowed function"),
    ("y + 1", "y", "unknown name 'y'"),
    ("x[0]", "[", "not part of the expression language"),
    ("'x'", "'", "not part of the expression language"),
    ("lambda: x", ":", "not part of the expression language"),
    ("x +", "end of expression", "ends too early"),
    ("x y", "y", "after a complete expression"),
    ("(x", "end of expression", "expected ')'"),
    ("sin(x, x)", "sin", "takes 1 argument"),
    ("atan2(x)", "atan2", "takes 2 arguments"),
    ("sin", "sin", "needs arguments"),
    ("1 < x < 2", "<", "chained comparisons"),
    ("1e999", "1e999", "out of range"),
    ("", "", "empty"),
])
def test_expressions_reject_what_is_not_the_grammar(expr: str, symbol: str, needle: str) -> None:
    with pytest.raises(ExpressionError) as err:
        parse(expr, {"x": ca.SX.sym("x")})
    assert err.value.symbol == symbol
    assert needle in str(err.value)
    assert repr(expr) in str(err.value)  # the message names the expression


def test_expressions_have_length_and_depth_limits() -> None:
    x = {"x": ca.SX.sym("x")}
    with pytest.raises(ExpressionError, match="longer than 4000"):
        parse("x+" * 2000 + "x", x)
    parse("+".join(["x"] * 1999), x)  # long but flat is fine
    deep = "(" * (expressions.MAX_DEPTH + 1) + "x" + ")" * (expressions.MAX_DEPTH + 1)
    with pytest.raises(ExpressionError, match="nested deeper than 100"):
        parse(deep, x)
    ok = "(" * expressions.MAX_DEPTH + "x" + ")" * expressions.MAX_DEPTH
    parse(ok, x)
    for chain in ("-" * 101 + "x", "sin(" * 101 + "x" + ")" * 101, "x^" * 101 + "x"):
        with pytest.raises(ExpressionError, match="nested deeper"):
            parse(chain, x)


def test_constant_arithmetic_follows_casadi_not_python() -> None:
    assert _value("1/0") == math.inf  # not ZeroDivisionError
    assert math.isnan(_value("(-8)^(1/3)"))  # not a complex number


# ---- model files ----------------------------------------------------------------------------
def test_example_model_declares_a_working_model() -> None:
    cls = declare(EXAMPLE.read_text())
    m = cls()
    assert (m.name, m.nx, m.nu, m.nz, m.continuous) == ("mass_spring", 3, 1, 1, True)
    assert m.state_names() == ["x", "v", "k"] and cls.estimated == ("k",)
    assert m.states[2].lower == 0 and m.states[2].nominal == 100
    assert m.p.m == 1.0 and m.p.c == 0.5
    # dx/dt = [v, (F - c v - k x)/m, 0] at x=0.1, v=0.2, k=50, F=3
    xdot = np.asarray(m.f_cont([0.1, 0.2, 50.0], [3.0])).ravel()
    np.testing.assert_allclose(xdot, [0.2, (3.0 - 0.5 * 0.2 - 50.0 * 0.1) / 1.0, 0.0])
    assert float(m.H([0.1, 0.2, 50.0], [3.0])) == 0.1
    # parameters override with validation; a wrong name or type names the parameter
    assert np.asarray(cls({"m": 2.0}).f_cont([0.1, 0.2, 50.0], [3.0])).ravel()[1] == \
        pytest.approx((3.0 - 0.1 - 5.0) / 2.0)
    with pytest.raises(ValueError, match="m"):
        cls({"m": "heavy"})
    with pytest.raises(ValueError, match="mass"):
        cls({"mass": 2.0})


def test_discrete_model_with_ts_and_derived() -> None:
    text = """
name: leaky
title: Leaky integrator
default_Ts: 0.5
states: [{name: s, unit: "1"}, {name: a, estimated}]
inputs: [{name: u}]
outputs: [{name: y}]
params: {g: {value: 2.0, unit: "1"}}
step:
  s: a*s + Ts*g*u
output: {y: s}
derived: {double_s: 2*s}
"""
    m = declare(text)()
    assert not m.continuous
    np.testing.assert_allclose(np.asarray(m.F([1.0, 0.9], [1.0])).ravel(), [0.9 + 0.5 * 2.0, 0.9])
    assert m.derived_names == ["double_s"]
    np.testing.assert_allclose(m.variable("double_s", np.array([[1.0, 0.9]]),
                                          np.array([[0.0]])), [2.0])
    m2 = declare(text)(Ts=0.1)  # Ts follows the instance
    np.testing.assert_allclose(float(m2.F([1.0, 0.9], [1.0])[0]), 0.9 + 0.1 * 2.0)


def test_json_model_file_is_accepted() -> None:
    data = yaml.safe_load(EXAMPLE.read_text())
    cls = declare(json.dumps(data, indent=1))
    assert cls.name == "mass_spring" and cls.digest == declare(EXAMPLE.read_text()).digest


def _errors(text: str) -> list[ModelFileError]:
    cls, errs = check(text)
    assert cls is None and errs
    return errs


def _edit(old: str, new: str) -> str:
    text = EXAMPLE.read_text()
    assert old in text
    return text.replace(old, new)


@pytest.mark.parametrize(("text", "line", "field", "needle"), [
    (_edit("(F - c*v - k*x)/m", "(F - c*v - k*x)/mass"), 17, "rhs.v", "unknown name 'mass'"),
    (_edit("x_meas: x", "x_meas: x.__class__"), 20, "output.x_meas", "attribute access"),
    (_edit("x_meas: x", "x_meas: system(x)"), 20, "output.x_meas", "'system' is not an allowed"),
    (_edit("  v: (F - c*v - k*x)/m\n", ""), 15, "rhs.v", "state 'v' has no rhs expression"),
    (_edit("  x_meas: x\n", "  y: x\n"), 20, "output.y", "'y' is not an output"),
    (_edit("name: mass_spring", "name: Mass-Spring"), 1, "name", "should match pattern"),
    (_edit("c: {value: 0.5", "c: {value: fast"), 14, "params.c.value", "valid number"),
    (_edit("{name: F, unit: N}", "{name: m, unit: N}"), 13, "params.m", "already used in inputs"),
    (_edit("{name: F, unit: N}", "{name: sin, unit: N}"), 9, "inputs.0.name", "reserved"),
    (_edit("{name: x_meas, unit: m}", "{name: x_meas, unit: m, colour: red}"), 11,
     "outputs.0.colour", "Extra inputs are not permitted"),
    (_edit("lower: 0,", "lower: 0, upper: -1,"), 7, "states.2.lower", "above upper"),
    (_edit("title: Mass-spring-damper with unknown stiffness\n", ""), 1, "title",
     "Field required"),
    (EXAMPLE.read_text() + "step: {x: x}\n", 15, "rhs", "exactly one of"),
    (EXAMPLE.read_text() + "title: again\n", 21, "title", "given twice"),
    (_edit("  v: (F - c*v - k*x)/m", "  v: yes"), 17, "rhs.v", "must be text or a number"),
    (_edit("  v: (F - c*v - k*x)/m", "  v: [1, 2]"), 17, "rhs.v", "valid"),
])
def test_bad_files_name_line_field_and_symbol(text: str, line: int, field: str,
                                              needle: str) -> None:
    errs = _errors(text)
    hit = [e for e in errs if e.field == field]
    assert hit, f"no error for {field}: {[str(e) for e in errs]}"
    assert hit[0].line == line, str(hit[0])
    assert needle in hit[0].message, str(hit[0])
    assert str(hit[0]).startswith(f"line {line}: {field}: ")


def test_yaml_aliases_anchors_size_and_junk_are_refused() -> None:
    bomb = "a: &a [1, 2]\nb: [*a, *a]\n"
    assert "anchors" in _errors(bomb)[0].message
    assert "aliases" in _errors("a: 1\nb: *x\n")[0].message
    assert _errors("a: 1\nb: *x\n")[0].line == 2
    big = EXAMPLE.read_text() + "#" * MAX_BYTES
    assert "larger than 64 KiB" in _errors(big)[0].message
    assert "nested deeper" in _errors("a: " + "[" * 30 + "]" * 30)[0].message
    assert _errors("name: [unclosed\n")[0].message.startswith("not valid YAML")
    unsafe = _errors("name: !!python/object/apply:os.system ['true']\n")[0]
    assert unsafe.line == 1 and "python/object" in unsafe.message
    assert "mapping" in _errors("- just\n- a list\n")[0].message


def test_every_problem_is_reported_at_once() -> None:
    text = _edit("x_meas: x", "x_meas: foo").replace("(F - c*v - k*x)/m", "bar(v)")
    fields = sorted(e.field for e in _errors(text))
    assert fields == ["output.x_meas", "rhs.v"]


def test_digest_ignores_comments_but_not_expressions() -> None:
    text = EXAMPLE.read_text()
    assert declare(text + "# a comment\n").digest == declare(text).digest
    assert declare(_edit("x_meas: x", "x_meas: 2*x")).digest != declare(text).digest
    assert declare(text).cache_identity() == {"declaration": declare(text).digest}


def test_declared_models_pickle_by_their_text() -> None:
    import pickle

    m = declare(EXAMPLE.read_text())({"c": 0.7}, Ts=0.02)
    m2 = pickle.loads(pickle.dumps(m))
    assert (m2.name, m2.p.c, m2.Ts) == ("mass_spring", 0.7, 0.02)
    np.testing.assert_array_equal(np.asarray(m2.F([0.1, 0.0, 90.0], [1.0])),
                                  np.asarray(m.F([0.1, 0.0, 90.0], [1.0])))


def test_the_branch_not_taken_does_not_leak_into_value_or_derivative() -> None:
    x = ca.SX.sym("x")
    e = parse("if_else(x > 0, sqrt(x), 0)", {"x": x})
    f = ca.Function("f", [x], [e, ca.jacobian(e, x)])
    assert [float(v) for v in f(-1.0)] == [0.0, 0.0]
    assert [float(v) for v in f(4.0)] == [2.0, 0.25]
