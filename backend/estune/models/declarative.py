"""User models declared in a YAML or JSON file, turned into ``Model`` subclasses.

``declare(text)`` reads a declaration (format: docs/models.md, "Your own model file"), checks it
and returns a ``DeclaredModel`` subclass that behaves like a built-in model: its ``Params`` is a
pydantic class made from ``params`` (so dataset-carried and job parameters override them with
validation), its expressions go through ``expressions.parse`` (never ``eval``).
Every problem is a ``ModelFileError`` naming the line, the field (``rhs.v``), and for an
expression the expression and the symbol; ``check(text)`` returns all of them at once for an
editor that validates as you type.

YAML is read with the safe loader, but aliases and anchors are refused (a few lines of aliases
expand to gigabytes), and so are texts over ``MAX_BYTES`` or nested deeper than ``MAX_NESTING``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from functools import cached_property
from typing import Any, ClassVar

import casadi as ca
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    field_validator,
)

from . import expressions
from .base import Model, ModelParams, Scene, Var
from .tuning_decl import TuningDecl

MAX_BYTES = 64 * 1024
MAX_NESTING = 20
#: at most this many states, inputs, outputs, params or derived quantities each
MAX_ITEMS = 200
NAME_RE = r"^[a-z][a-z0-9_]*$"
SYMBOL_RE = r"^[A-Za-z][A-Za-z0-9_]*$"
#: names with a meaning in expressions (functions, pi) or in ``step`` (the sample time)
RESERVED = expressions.RESERVED | {"Ts"}


class ModelFileError(ValueError):
    """One problem of a model file: ``line`` (1-based, None when unknown), ``field`` (a dotted
    path such as ``rhs.v`` or ``states.2.lower``) and ``message``."""

    def __init__(self, line: int | None, field: str, message: str) -> None:
        self.line, self.field, self.message = line, field, message
        where = f"line {line}: " if line else ""
        super().__init__(f"{where}{field + ': ' if field else ''}{message}")

    def to_dict(self) -> dict[str, Any]:
        return {"line": self.line, "field": self.field, "message": self.message}


# ---- the file's shape --------------------------------------------------------------------
#: an expression: text or a number (bool first so that YAML's `yes`/`on` stay booleans and are
#: refused by ``_entries_errors`` with their key, instead of being read as 1)
Expr = bool | str | float | int


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", str_strip_whitespace=True)


class VarDecl(_Strict):
    name: str = Field(pattern=SYMBOL_RE, max_length=64)
    unit: str = Field(default="", max_length=64)
    lower: float | None = None
    upper: float | None = None
    nominal: float | None = Field(default=None, allow_inf_nan=False)
    description: str = Field(default="", max_length=1000)
    #: an augmented parameter (a state with zero dynamics unless given)
    estimated: bool = False

    @field_validator("estimated", mode="before")
    @classmethod
    def _bare_flag(cls, v: Any) -> Any:
        return True if v is None else v  # `{..., estimated}` in flow YAML: key without value

    @field_validator("unit", "description", mode="before")
    @classmethod
    def _none_is_empty(cls, v: Any) -> Any:
        return "" if v is None else v

    def var(self) -> Var:
        lower = -math.inf if self.lower is None else self.lower
        upper = math.inf if self.upper is None else self.upper
        if self.nominal is not None:
            nominal = self.nominal
        elif math.isfinite(lower) and math.isfinite(upper):
            nominal = max(abs(lower), abs(upper)) or 1.0
        else:
            nominal = 1.0
        return Var(self.name, self.unit, lower, upper, nominal, self.description)


class ParamDecl(_Strict):
    value: float = Field(allow_inf_nan=False)
    unit: str = Field(default="", max_length=64)
    description: str = Field(default="", max_length=1000)
    lower: float | None = Field(default=None, allow_inf_nan=False)
    upper: float | None = Field(default=None, allow_inf_nan=False)


class ModelDecl(_Strict):
    name: str = Field(pattern=NAME_RE, max_length=64)
    title: str = Field(min_length=1, max_length=200)
    description: str = Field(default="", max_length=4000)
    default_Ts: float = Field(gt=0, allow_inf_nan=False)
    default_substeps: int = Field(default=1, ge=1, le=1000)
    states: list[VarDecl] = Field(min_length=1, max_length=MAX_ITEMS)
    inputs: list[VarDecl] = Field(default_factory=list, max_length=MAX_ITEMS)
    outputs: list[VarDecl] = Field(min_length=1, max_length=MAX_ITEMS)
    params: dict[str, ParamDecl] = Field(default_factory=dict, max_length=MAX_ITEMS)
    rhs: dict[str, Expr] | None = None
    step: dict[str, Expr] | None = None
    output: dict[str, Expr]
    derived: dict[str, Expr] = Field(default_factory=dict, max_length=MAX_ITEMS)
    #: how the 3-D view draws a run (a vehicle): signal names of its speed, wheel speeds and,
    #: optionally, position, heading and steering (``models.base.Scene``)
    scene: Scene | None = None
    #: default ARMSE variables and model-specific tuning objectives with their channels
    #: (``models.tuning_decl``), e.g. ``{coulomb_soc: {state, current, capacity}}``
    tuning: TuningDecl | None = None


# ---- reading YAML safely, with line numbers ----------------------------------------------
Path_ = tuple[str | int, ...]


def _load(text: str) -> tuple[Any, dict[Path_, int]]:
    """The document and a map from each key path to its (1-based) line."""
    if len(text.encode("utf-8", "replace")) > MAX_BYTES:
        raise ModelFileError(None, "", f"model file larger than {MAX_BYTES // 1024} KiB")
    try:
        depth = 0
        for ev in yaml.parse(text, Loader=yaml.SafeLoader):
            line = ev.start_mark.line + 1 if ev.start_mark else None
            if isinstance(ev, yaml.AliasEvent):
                raise ModelFileError(line, "", "YAML aliases (*name) are not allowed")
            if getattr(ev, "anchor", None):
                raise ModelFileError(line, "", "YAML anchors (&name) are not allowed")
            if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_NESTING:
                    raise ModelFileError(line, "", f"nested deeper than {MAX_NESTING} levels")
            elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        from estune.yamlio import SafeLoader  # safe_load, with 1e-05 read as a number

        data = yaml.load(text, Loader=SafeLoader)  # noqa: S506
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise ModelFileError(mark.line + 1 if mark else None, "",
                             f"not valid YAML/JSON: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise ModelFileError(None, "", f"not valid YAML/JSON: {exc}") from None
    lines: dict[Path_, int] = {}
    if node is not None:
        _walk(node, (), lines)
    return data, lines


def _walk(node: yaml.Node, path: Path_, lines: dict[Path_, int]) -> None:
    lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        seen: set[str] = set()
        for key, value in node.value:
            k = str(key.value)
            if k in seen:  # safe_load keeps the last silently; a model must say it once
                raise ModelFileError(key.start_mark.line + 1, ".".join(map(str, path + (k,))),
                                     "given twice")
            seen.add(k)
            lines[path + (k,)] = key.start_mark.line + 1
            _walk(value, path + (k,), lines)
            lines[path + (k,)] = key.start_mark.line + 1
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, path + (i,), lines)


def _line(lines: dict[Path_, int], path: Path_) -> int | None:
    for n in range(len(path), -1, -1):
        if path[:n] in lines:
            return lines[path[:n]]
    return None


def _field(path: Path_) -> str:
    return ".".join(str(p) for p in path)


# ---- checking -----------------------------------------------------------------------------
def _shape_errors(exc: ValidationError, lines: dict[Path_, int]) -> list[ModelFileError]:
    out: list[ModelFileError] = []
    seen: set[str] = set()
    for err in exc.errors():
        loc = tuple(err["loc"])
        while len(loc) > 2 and loc[-1] in ("bool", "str", "float", "int"):
            loc = loc[:-1]  # pydantic's tag of the union member (an expression's text/number)
        msg = str(err["msg"]).removeprefix("Value error, ")
        if _field(loc) not in seen:  # one line per field (a union reports each member)
            seen.add(_field(loc))
            out.append(ModelFileError(_line(lines, loc), _field(loc), msg))
    return out


def _names_errors(d: ModelDecl, lines: dict[Path_, int]) -> list[ModelFileError]:
    """Names: unique where they share a namespace, not reserved; bounds ordered."""
    errs: list[ModelFileError] = []
    owner: dict[str, str] = {}
    groups: list[tuple[str, list[str]]] = [
        ("states", [v.name for v in d.states]), ("inputs", [v.name for v in d.inputs]),
        ("params", list(d.params))]
    for group, names in groups:
        for i, n in enumerate(names):
            path: Path_ = (group, n) if group == "params" else (group, i, "name")
            if group == "params" and not re.match(SYMBOL_RE, n):
                errs.append(ModelFileError(_line(lines, path), _field(path),
                                           f"parameter name {n!r} must match {SYMBOL_RE}"))
            if n in RESERVED or n.startswith("__"):
                errs.append(ModelFileError(_line(lines, path), _field(path),
                                           f"{n!r} is a reserved name"))
            elif n in owner:
                errs.append(ModelFileError(_line(lines, path), _field(path),
                                           f"name {n!r} is already used in {owner[n]}"))
            owner.setdefault(n, group)
    seen_out: set[str] = set()
    for i, v in enumerate(d.outputs):
        path = ("outputs", i, "name")
        # an output may share a state's name (a measured state); never an input's or a param's
        if v.name in seen_out or owner.get(v.name) in ("inputs", "params"):
            errs.append(ModelFileError(_line(lines, path), _field(path),
                                       f"name {v.name!r} is already used"))
        if v.estimated:
            errs.append(ModelFileError(_line(lines, ("outputs", i)), f"outputs.{i}.estimated",
                                       "only states can be estimated parameters"))
        seen_out.add(v.name)
    for i, v in enumerate(d.inputs):
        if v.estimated:
            errs.append(ModelFileError(_line(lines, ("inputs", i)), f"inputs.{i}.estimated",
                                       "only states can be estimated parameters"))
    for n in d.derived:
        path = ("derived", n)
        if n in owner or n in seen_out or n in RESERVED or not re.match(SYMBOL_RE, n):
            errs.append(ModelFileError(_line(lines, path), _field(path),
                                       f"derived name {n!r} is reserved or already used"))
    for group, items in (("states", d.states), ("inputs", d.inputs), ("outputs", d.outputs)):
        for i, v in enumerate(items):
            if v.lower is not None and v.upper is not None and v.lower > v.upper:
                path = (group, i, "lower")
                errs.append(ModelFileError(_line(lines, path), _field(path),
                                           f"lower {v.lower:g} is above upper {v.upper:g}"))
    for n, p in d.params.items():
        if (p.lower is not None and p.value < p.lower) or (p.upper is not None
                                                            and p.value > p.upper):
            path = ("params", n, "value")
            errs.append(ModelFileError(_line(lines, path), _field(path),
                                       f"value {p.value:g} outside its bounds"))
    if d.scene is not None:
        signals = {v.name for v in d.states} | {v.name for v in d.outputs}
        for key, value in d.scene.model_dump().items():
            for n in value if isinstance(value, tuple | list) else [value]:
                if isinstance(n, str) and n not in signals:
                    path = ("scene", key)
                    errs.append(ModelFileError(_line(lines, path), _field(path),
                                               f"{n!r} is not a state or output"))
    if d.tuning is not None:
        for field, message in d.tuning.problems(
                states=[v.name for v in d.states], inputs=[v.name for v in d.inputs],
                outputs=[v.name for v in d.outputs], params=list(d.params),
                derived=list(d.derived)):
            path = tuple(int(p) if p.isdigit() else p for p in field.split("."))
            errs.append(ModelFileError(_line(lines, path), field, message))
    return errs


def _entries_errors(d: ModelDecl, lines: dict[Path_, int]) -> list[ModelFileError]:
    """Dynamics and outputs: exactly one of rhs/step, an entry for each state and output."""
    errs: list[ModelFileError] = []
    if (d.rhs is None) == (d.step is None):
        errs.append(ModelFileError(_line(lines, ("rhs",)) or _line(lines, ("step",)), "rhs",
                                   "give exactly one of `rhs` (continuous) or `step` "
                                   "(discrete)"))
        return errs
    for section, entries in (("rhs", d.rhs), ("step", d.step), ("output", d.output),
                             ("derived", d.derived)):
        for n, e in (entries or {}).items():
            if isinstance(e, bool):  # YAML reads yes/no/on/off as booleans
                errs.append(ModelFileError(_line(lines, (section, n)), f"{section}.{n}",
                                           f"an expression must be text or a number, got "
                                           f"{e!r} (quote it)"))
    key = "rhs" if d.rhs is not None else "step"
    dyn = d.rhs if d.rhs is not None else d.step
    assert dyn is not None
    states = {v.name: v for v in d.states}
    for n in dyn:
        if n not in states:
            errs.append(ModelFileError(_line(lines, (key, n)), f"{key}.{n}",
                                       f"{n!r} is not a state; states: {list(states)}"))
    for v in d.states:
        if v.name not in dyn and not v.estimated:
            errs.append(ModelFileError(_line(lines, (key,)), f"{key}.{v.name}",
                                       f"state {v.name!r} has no {key} expression"))
    outs = [v.name for v in d.outputs]
    for n in d.output:
        if n not in outs:
            errs.append(ModelFileError(_line(lines, ("output", n)), f"output.{n}",
                                       f"{n!r} is not an output; outputs: {outs}"))
    for n in outs:
        if n not in d.output:
            errs.append(ModelFileError(_line(lines, ("output",)), f"output.{n}",
                                       f"output {n!r} has no expression"))
    return errs


def _expression_errors(d: ModelDecl, lines: dict[Path_, int]) -> list[ModelFileError]:
    """Parse every expression once on symbols (parameters as symbols too)."""
    errs: list[ModelFileError] = []
    base = {**{v.name: ca.SX.sym(v.name) for v in d.states},
            **{v.name: ca.SX.sym(v.name) for v in d.inputs},
            **{n: ca.SX.sym(n) for n in d.params}}
    sections: list[tuple[str, dict[str, Expr], dict[str, Any]]] = [
        ("rhs", d.rhs or {}, base), ("step", d.step or {}, {**base, "Ts": ca.SX.sym("Ts")}),
        ("output", d.output, base), ("derived", d.derived, base)]
    for key, entries, names in sections:
        for n, e in entries.items():
            try:
                expressions.parse(str(e), names)
            except expressions.ExpressionError as exc:
                errs.append(ModelFileError(_line(lines, (key, n)), f"{key}.{n}", str(exc)))
    return errs


def check(text: str) -> tuple[type[DeclaredModel] | None, list[ModelFileError]]:
    """(the model class, []) for a good declaration, else (None, every problem found)."""
    try:
        data, lines = _load(text)
    except ModelFileError as exc:
        return None, [exc]
    if not isinstance(data, dict):
        return None, [ModelFileError(1, "", "a model file is a mapping (name:, title:, "
                                            "states:, ...)")]
    try:
        decl = ModelDecl.model_validate(data)
    except ValidationError as exc:
        return None, _shape_errors(exc, lines)
    errs = _names_errors(decl, lines) + _entries_errors(decl, lines)
    if not errs:
        errs = _expression_errors(decl, lines)
    if errs:
        return None, errs
    return _build_class(decl, text), []


def declare(text: str) -> type[DeclaredModel]:
    """The model class of a declaration; raises the first ``ModelFileError``."""
    cls, errs = check(text)
    if cls is None:
        raise errs[0]
    return cls


# ---- the model class ----------------------------------------------------------------------
def _params_class(decl: ModelDecl) -> type[ModelParams]:
    fields: dict[str, Any] = {}
    for n, p in decl.params.items():
        desc = f"{p.description} [{p.unit}]" if p.unit else p.description
        fields[n] = (float, Field(default=p.value, description=desc.strip(), allow_inf_nan=False,
                                  ge=p.lower, le=p.upper,
                                  json_schema_extra={"unit": p.unit}))
    cls: type[ModelParams] = create_model(  # type: ignore[call-overload]
        f"{decl.name}_params", __base__=ModelParams, **fields)
    return cls


def digest_of(decl: ModelDecl) -> str:
    """SHA-256 of the declaration's content (comments and layout do not count)."""
    # the scene and tuning say how to draw and score a run: never the compiled code's identity
    blob = json.dumps(decl.model_dump(mode="json", exclude={"scene", "tuning"}),
                      sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()


def _build_class(decl: ModelDecl, text: str) -> type[DeclaredModel]:
    attrs = {
        "name": decl.name, "title": decl.title, "description": decl.description,
        "states": tuple(v.var() for v in decl.states),
        "inputs": tuple(v.var() for v in decl.inputs),
        "outputs": tuple(v.var() for v in decl.outputs),
        "Params": _params_class(decl), "continuous": decl.rhs is not None,
        "default_Ts": decl.default_Ts, "default_substeps": decl.default_substeps,
        "declaration": decl, "text": text, "digest": digest_of(decl),
        "estimated": tuple(v.name for v in decl.states if v.estimated),
        "scene": decl.scene, "tuning": decl.tuning or TuningDecl(),
    }
    cls = type(f"Declared_{decl.name}", (DeclaredModel,), attrs)
    return cls


def _rebuild(text: str, params: dict[str, Any], Ts: float, substeps: int) -> DeclaredModel:
    return declare(text)(params, Ts=Ts, substeps=substeps)


class DeclaredModel(Model):
    """A model made from a declaration (see ``declare``); subclasses are built per file."""

    declaration: ClassVar[ModelDecl]
    text: ClassVar[str]
    digest: ClassVar[str]
    #: names of the states flagged ``estimated`` (augmented parameters)
    estimated: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def cache_identity(cls) -> dict[str, Any]:
        return {"declaration": cls.digest}

    def __reduce__(self) -> Any:
        # the class is made at run time: rebuild it from the text in the other process
        return (_rebuild, (self.text, self.p.model_dump(), self.Ts, self.substeps))

    def _names(self, x: ca.SX, u: ca.SX) -> dict[str, Any]:
        names: dict[str, Any] = {v.name: x[i] for i, v in enumerate(self.states)}
        names.update({v.name: u[i] for i, v in enumerate(self.inputs)})
        names.update({n: ca.SX(float(getattr(self.p, n))) for n in self.declaration.params})
        return names

    def _function(self, key: str) -> ca.Function:
        """One SX function of (x, u) for a section, parsed once per instance."""
        x, u, Ts = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("Ts")
        names = self._names(x, u)
        d = self.declaration
        if key == "output":
            out = [expressions.parse(str(d.output[v.name]), names) for v in self.outputs]
        elif key == "derived":
            out = [expressions.parse(str(e), names) for e in d.derived.values()]
        else:
            entries = d.rhs if key == "rhs" else d.step
            assert entries is not None
            if key == "step":
                names["Ts"] = Ts
            # an estimated state without an entry is constant: zero rate, or x+ = x
            default = {"rhs": lambda n: "0", "step": lambda n: n}[key]
            out = [expressions.parse(str(entries.get(v.name, default(v.name))), names)
                   for v in self.states]
        body = ca.vertcat(*out) if out else ca.SX(0, 1)
        args = [x, u, Ts] if key == "step" else [x, u]
        return ca.Function(f"{self.name}_{key}", args, [body])

    @cached_property
    def _functions(self) -> dict[str, ca.Function]:
        keys = ["rhs" if self.continuous else "step", "output", "derived"]
        return {k: self._function(k) for k in keys}

    def rhs(self, x: ca.SX, u: ca.SX) -> ca.SX:
        if not self.continuous:
            raise NotImplementedError(f"model {self.name!r} is discrete (declares `step`)")
        return self._functions["rhs"](x, u)

    def step(self, x: ca.SX, u: ca.SX, Ts: float) -> ca.SX:
        if self.continuous:
            raise NotImplementedError(f"model {self.name!r} is continuous (declares `rhs`)")
        return self._functions["step"](x, u, Ts)

    def output(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return self._functions["output"](x, u)

    def derived(self, x: ca.SX, u: ca.SX) -> dict[str, ca.SX]:
        names = list(self.declaration.derived)
        if not names:
            return {}
        vals = self._functions["derived"](x, u)
        return {n: vals[i] for i, n in enumerate(names)}

    def describe(self) -> dict[str, Any]:
        info = super().describe()
        info["source"] = "user"
        info["text"] = self.text
        return info
