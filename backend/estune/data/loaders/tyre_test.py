"""Flat-track tyre test data in the FSAE TTC layout (Calspan TIRF channels).

Channels: ET [s], V [kph], SA, IA [deg], SL [-], P [kPa], FX, FY, FZ [N] (FZ < 0 under load,
SAE signs as distributed), MZ, MX [N m], plus temperatures and radii. A file is a MATLAB v5
file with one N×1 variable per channel (optionally a ``channel`` struct with names and units)
or a CSV with those column names.

Some published files obscure channels: ``cornering.mat`` of the de-identified demo set has SL
and the wheel speed N (and so SR, RE) blanked. A channel is treated as blanked when its values
are constant or, for SL, when the file is a pure cornering test (``testid == 'Cornering'``) —
blanked channels are listed in ``meta["blanked"]`` and never used as inputs.

As a ``Dataset``: the file is an excerpt of sweeps with time gaps between them, so ``t`` is the
sample clock (``k · dt`` with the file's sampling step) and the original elapsed time stays in
``meta``/the ``ET`` output; inputs are the operating conditions (SA, SL, IA, P, FZ, V; SA and
IA in rad, FZ as a positive load), outputs the measured FX, FY, MZ.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from estune.data.schema import Dataset, DatasetImportError

REQUIRED = ("SA", "FZ")
CHANNELS = ("ET", "V", "N", "SA", "IA", "RL", "RE", "P", "FX", "FY", "FZ", "MX", "MZ", "NFX",
            "NFY", "RST", "TSTI", "TSTC", "TSTO", "AMBTMP", "SR", "SL")
UNITS = {"ET": "s", "V": "kph", "N": "rpm", "SA": "deg", "IA": "deg", "RL": "cm", "RE": "cm",
         "P": "kPa", "FX": "N", "FY": "N", "FZ": "N", "MX": "N m", "MZ": "N m", "SL": "1",
         "SR": "1", "NFX": "1", "NFY": "1"}
LICENCE = ("De-identified FSAE TTC data published with permission of the Formula SAE Tire Test "
           "Consortium (FSAE TTC), tested at Calspan TIRF, for demonstration purposes with the "
           "Magic Formula Tyre Library (teasit/magic-formula-tyre-library, GPL-3.0 code). Raw "
           "TTC data is restricted to consortium members: do not redistribute.")


@dataclass
class TyreTest:
    """One test run: channels as 1-D arrays (TTC units and signs), with metadata."""

    name: str
    channels: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    testid: str = ""
    tireid: str = ""
    source: str = ""
    blanked: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        if key in self.blanked:
            raise DatasetImportError(f"channel {key!r}: blanked in this file")
        if key not in self.channels:
            raise DatasetImportError(f"channel {key!r}: not in this file")
        return self.channels[key]

    def __len__(self) -> int:
        return len(self.channels["FZ"])


def _mat_str(v: Any) -> str:
    if isinstance(v, np.ndarray):
        v = v.tolist()
    return str(v) if v is not None else ""


def read_tyre_test(path: str | Path) -> TyreTest:
    """Read a TTC-style ``.mat`` (v5) or ``.csv`` file."""
    p = Path(path)
    if p.suffix.lower() == ".mat":
        import scipy.io as sio

        try:
            raw = sio.loadmat(p, squeeze_me=True)
        except Exception as exc:  # scipy raises several types for unreadable files
            raise DatasetImportError(f"file: cannot read {p.name} as a MATLAB v5 file: {exc}") \
                from None
        chans = {k: np.asarray(v, dtype=float).ravel() for k, v in raw.items()
                 if k in CHANNELS and isinstance(v, np.ndarray) and v.dtype.kind in "fiu"}
        units = dict(UNITS)
        ch = raw.get("channel")
        if ch is not None and ch.dtype.names and {"name", "units"} <= set(ch.dtype.names):
            units.update(dict(zip(list(ch["name"].item()), list(ch["units"].item()), strict=False)))
        testid, tireid, source = (_mat_str(raw.get(k)) for k in ("testid", "tireid", "source"))
    else:
        from estune.data.loaders.tabular import read_csv_columns

        cols = read_csv_columns(p)
        chans = {k: v for k, v in cols.items() if k in CHANNELS}
        units, testid, tireid, source = dict(UNITS), "", "", ""
    for c in REQUIRED:
        if c not in chans:
            raise DatasetImportError(f"channel {c!r}: missing (a tyre test needs {REQUIRED})")
    n = len(chans["FZ"])
    for k, v in chans.items():
        if len(v) != n:
            raise DatasetImportError(f"channel {k!r}: {len(v)} samples, FZ has {n}")
    blanked = [k for k, v in chans.items() if k != "RUN" and np.ptp(v) == 0]
    cornering = testid.lower() == "cornering" or "cornering" in p.stem.lower()
    if cornering:
        blanked += [k for k in ("SL", "N", "SR", "RE") if k in chans and k not in blanked]
    return TyreTest(name=p.stem, channels=chans, units=units, testid=testid, tireid=tireid,
                    source=source, blanked=sorted(set(blanked)))


def load_tyre_dataset(path: str | Path, name: str, mapping: Any = None, *, fmt: str = "tyre-ttc",
                      provenance: dict[str, Any] | None = None, nonfinite: Any = None) -> Dataset:
    """Loader of tyre-ttc (``data.loaders``): a tyre test as a ``Dataset`` (see the module
    docstring for the layout; ``mapping`` and ``nonfinite`` do not apply)."""
    tt = read_tyre_test(path)
    et = tt.channels.get("ET")
    dt = float(np.median(np.diff(et))) if et is not None and len(et) > 1 else 0.01
    if not dt > 0:
        raise DatasetImportError("channel 'ET': elapsed time does not increase")
    conv = {"SA": np.deg2rad, "IA": np.deg2rad, "FZ": np.abs}
    inputs: list[str] = [c for c in ("SA", "SL", "IA", "P", "FZ", "V") if c in tt.channels
              and c not in tt.blanked]
    outputs: list[str] = [c for c in ("FX", "FY", "MZ", "ET")
                          if c in tt.channels and c not in tt.blanked]
    for c in inputs + outputs:
        if not np.all(np.isfinite(tt.channels[c])):
            raise DatasetImportError(f"channel {c!r}: contains NaN/Inf")

    def col(c: str) -> np.ndarray:
        return conv.get(c, np.asarray)(tt.channels[c])

    units: dict[str, str] = {c: tt.units.get(c, UNITS.get(c, "")) for c in inputs + outputs}
    units.update({"SA": "rad", "IA": "rad", "t": "s"})
    gaps = int(np.sum(np.diff(et) > 5 * dt)) if et is not None else 0
    meta = {"testid": tt.testid, "tireid": tt.tireid, "blanked": tt.blanked,
            "conventions": "SA, IA in rad; FZ = |FZ| (load > 0); FX, FY, MZ in TTC/SAE signs; "
                           "t is the sample clock, ET the test's elapsed time",
            "time_gaps": gaps}
    prov = {"source": "FSAE TTC flat-track test (Calspan TIRF), de-identified",
            "licence": LICENCE, "file_source_note": tt.source, **(provenance or {})}
    return Dataset(name=name, t=np.arange(len(tt)) * dt,
                   U=np.column_stack([col(c) for c in inputs]),
                   Z=np.column_stack([col(c) for c in outputs]),
                   input_names=inputs, output_names=outputs, units=units, provenance=prov,
                   meta=meta)
