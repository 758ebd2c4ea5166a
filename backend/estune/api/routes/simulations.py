"""/api/simulations: simulate any model (the generic simulator, docs/simulate.md) and answer
the dataset detail of GET /api/datasets/{name}; ``save_as`` stores it as a dataset, and
``model_text`` simulates a model declaration that is not stored.

Options are checked (and the sample count compared with ``MAX_QUICK_SAMPLES``) before
anything is simulated; errors are 422s naming the field (``spec.inputs.F.kind: ...``).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends
from pydantic import BaseModel, ConfigDict, Field, StrictBool

from ..deps import Service, require_token, service
from ..errors import ApiError
from ..schemas import errors
from ..schemas.simulations import SimulationOut
from .datasets import preview

router = APIRouter(prefix="/simulations", tags=["simulations"])


class SimulationIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    spec: dict[str, Any] = Field(description="model: NAME plus the generic simulator's "
                                 "options (duration, Ts, x0, inputs, parameters, ...)")
    seed: int = Field(default=0, ge=0, description="measurement and process noise seed")
    noise: float = Field(default=0.0, ge=0, allow_inf_nan=False,
                         description="measurement noise as a fraction of each channel's rms")
    model_text: str | None = Field(default=None, max_length=70_000,
                                   description="a model declaration to simulate unsaved")
    save_as: str | None = Field(default=None, pattern=r"^[a-z0-9][a-z0-9._-]{0,63}$",
                                description="store the result as this dataset")
    overwrite: StrictBool = False
    width: int = Field(default=1000, ge=2, le=20_000, description="preview points")


def _spec_error(exc: ValueError) -> ApiError:
    # the simulator names options as ``options.<path>``; in this body they live under spec
    msg = str(exc)
    msg = "spec." + msg[len("options."):] if msg.startswith("options.") else f"spec: {msg}"
    return ApiError(422, msg, field=msg.split(":", 1)[0])


def _declared(text: str, spec: dict[str, Any]) -> Any:
    from estune.models.user_models import validate_model_text

    cls, errs = validate_model_text(text)
    if cls is None:
        first = errs[0] if errs else None
        field = f"model_text.{first.field}" if first is not None and first.field \
            else "model_text"
        raise ApiError(422, f"model_text: {first or 'not a valid model file'}", field=field)
    if spec.get("model", cls.name) != cls.name:
        raise ApiError(422, f"spec.model: {spec['model']!r} is not the declared model "
                       f"{cls.name!r}", field="spec.model")
    return cls


@router.post("", dependencies=[Depends(require_token)], response_model=SimulationOut,
             responses=errors(401, 409, 422), response_model_exclude_unset=True)
def simulate(body: SimulationIn, svc: Service = Depends(service)) -> dict[str, Any]:
    """Simulate ``spec`` with ``seed`` and ``noise``; the dataset detail with a preview."""
    from estune.data.registry import describe_dataset, save_dataset
    from estune.data.simulate_model import plan_options, run_plan, spec_options

    try:
        options = spec_options(body.spec)
    except ValueError as exc:
        raise ApiError(422, str(exc), field="spec") from None
    if body.model_text is not None:
        options["model"] = _declared(body.model_text, options)
    try:
        pl = plan_options(options)
    except ValueError as exc:
        raise _spec_error(exc) from None
    limit = svc.settings.max_quick_samples
    if pl.samples > limit:  # checked before anything is allocated
        raise ApiError(422, f"spec.duration: {pl.samples} samples, more than this server's "
                       f"limit of {limit} (MAX_QUICK_SAMPLES); shorten it or run a job",
                       field="spec.duration")
    try:
        ds = run_plan(pl, body.seed, body.noise)
    except ValueError as exc:
        raise _spec_error(exc) from None
    if body.model_text is not None:  # the declaration travels with the data it made
        ds.provenance["model_text"] = body.model_text
    info = describe_dataset(ds)
    info["source"] = "simulated"
    if body.save_as is not None:
        ds.name = body.save_as
        save_dataset(ds, overwrite=body.overwrite)  # 409 when it exists (errors.install)
        svc.datasets.discard(lambda k: k[0] == body.save_as)
        info.update(name=ds.name, source="imported", saved_as=ds.name)
    info["preview"] = preview(ds, min(body.width, svc.settings.max_trace_width))
    return info
