"""The paper's claims under every reading the paper leaves open (docs/model.md §14), one at a time.

::

    from comparison.studies.readings import READINGS, run_readings
    result = run_readings(paper_grid(PAPER_BUNDLES, PAPER_THICKNESSES_MM), spec, Store("out/store"))
    result.judged["cable law: exact"]["3b"].verdict      # claim 3b under the exact cable law
    robustness(result)                                    # which claims hold under every reading

Each :class:`Reading` changes one scene key from docs/model.md's default (§2-§7); the paper's sweep
(3 bundles x 10-60 mm) is run under each one through :func:`comparison.sweep.run_sweep` (same
store, resume and executors as every sweep; the default reading's runs are the reproduction's
own reference runs, same key), and every §11 claim is judged on each reading's runs with
:func:`comparison.studies.claims.judge`.

One engine is enough: a reading changes the model, not the way it is integrated, and both
engines implement every reading (the cross-engine tests of each law and ``reproduce``, which
runs both engines on the default reading, check that they agree).  So the readings run on the
reference engine only, at its default method.

The first-mode mass fraction.  A lumped mass m on the lumped transverse spring c_x = 4H/L has
the frequency sqrt(c_x/m); the span's first mode, a taut string of tension H and mass per length
mu~, has omega_1 = (pi/L) sqrt(H/mu~).  Equal frequencies need
m = (4H/L) / omega_1^2 = (4H/L) L^2 mu~ / (pi^2 H) = (4/pi^2) mu~ L,
a fraction 4/pi^2 = 0.405 of the span's mass instead of docs/model.md's 1/2 (the vertical spring,
stiffened by the cable's stretch, is not matched by it: the reading fits the transverse mode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from comparison.engines import ENGINES, MethodSpec
from comparison.store import RunRecord, Store
from comparison.studies.claims import CLAIMS, Judgement, judge, metric_table
from comparison.sweep import Task, plan, run_sweep
from reference.scene import Scene, preset

FIRST_MODE_MASS_FRACTION = 4.0 / math.pi**2
"""Share of the span mass whose frequency on the spring 4H/L is the span's first mode [-]."""


@dataclass(frozen=True)
class Reading:
    """One alternative reading: scene keys changed from docs/model.md's default.

    Attributes
    ----------
    name : str
        Short label for tables and legends.
    changes : dict
        Scene key -> value ({} for docs/model.md's own reading).
    note : str
        What the reading is, and where it comes from.
    """

    name: str
    changes: Mapping[str, Any] = field(default_factory=dict)
    note: str = ""


DEFAULT_READING = Reading("docs/model.md", {}, "§2-§7 as written: cubic fit on max(1 m, 2Δf), the "
                          "paper's dashpots, half the span mass, d_s with E_s/3")

READINGS: tuple[Reading, ...] = (
    DEFAULT_READING,
    Reading("cable law: exact", {"model.cable_law": "exact"},
            "the exact inverse of the parabolic point-load law instead of its cubic fit (§3)"),
    Reading("cable law: catenary", {"model.cable_law": "catenary"},
            "the elastic catenary's statics, point-load law and transverse stiffness (§14)"),
    Reading("damping: modal", {"model.cable_damping": "modal"},
            "the span's first-mode damping at ξ_c of critical on the lumped mass (§14)"),
    Reading("mass: 4/π²", {"model.modal_mass_fraction": FIRST_MODE_MASS_FRACTION},
            f"{FIRST_MODE_MASS_FRACTION:.3f} of the span mass lumped, the share whose frequency "
            "on the spring 4H/L is the span's first mode (instead of 1/2, §2)"),
    Reading("spacer damping: E_s", {"model.spacer_damping_modulus": "youngs"},
            "d_s with Young's modulus E_s instead of the secant E_s/3 (§5)"),
    Reading("fit range: ±Δf", {"model.fit_half_range": "delta-f"},
            "the cubic fitted on [−Δf, +Δf], the range the shedding cable moves, instead of "
            "max(1 m, 2Δf) (§3)"),
    Reading("ice: composite", {"model.ice_stiffness": "composite"},
            "the iced cable stretches as conductor and ice, EA + E_ice A_ice, instead of ice that "
            "adds load only (§2)"),
    Reading("diagonals: own length", {"spacer.diagonal_constants": "member-length"},
            "the quad's diagonals with constants built with their own length √2 l_s instead of "
            "l_s (§5)"),
    Reading("transverse law: exact", {"model.transverse_law": "exact"},
            "the exact transverse point-load law P_x(x) instead of its linearisation "
            "c_x = 4H/L (§4)"),
)
"""docs/model.md's reading first, then each alternative of §14 and §2-§5 on its own."""


def default_spec() -> MethodSpec:
    """The reference engine at its default method and settings."""
    return MethodSpec("reference", ENGINES["reference"].default_method, {})


@dataclass(frozen=True)
class ReadingsResult:
    """The paper's sweep under every reading, judged.

    Attributes
    ----------
    readings : tuple of Reading
    grid : tuple of (str, float)
        (bundle, ice mm) of every scene.
    spec : MethodSpec
    records : tuple of RunRecord
        Reading-major: ``records[i * len(grid) + k]`` is reading i at scene k.
    judged : dict
        Reading name -> claim number -> :class:`Judgement`.
    n_run, n_cached : int
        Runs computed now / taken from the store.
    wall_time_s : float
        Wall time of the sweep [s].
    """

    readings: tuple[Reading, ...]
    grid: tuple[tuple[str, float], ...]
    spec: MethodSpec
    records: tuple[RunRecord, ...]
    judged: dict[str, dict[str, Judgement]]
    n_run: int
    n_cached: int
    wall_time_s: float

    def records_of(self, reading: Reading) -> tuple[RunRecord, ...]:
        """The runs of one reading, in grid order."""
        i = self.readings.index(reading)
        m = len(self.grid)
        return self.records[i * m:(i + 1) * m]

    @property
    def failed(self) -> tuple[RunRecord, ...]:
        """Runs that failed, timed out, raised, or whose static solve failed."""
        return tuple(r for r in self.records if not r.ok)


def reading_scenes(grid: Sequence[tuple[str, float]], reading: Reading) -> list[Scene]:
    """The grid's paper scenes (presets at each ice thickness) under one reading."""
    return [preset(b).with_({"ice.thickness": t / 1000.0, **reading.changes}) for b, t in grid]


def reading_tasks(grid: Sequence[tuple[str, float]], spec: MethodSpec,
                  readings: Sequence[Reading] = READINGS) -> list[Task]:
    """Every reading's scenes with the spec, reading-major."""
    return [task for reading in readings for task in plan(reading_scenes(grid, reading), [spec])]


def _judged(readings, grid, spec, sweep_records) -> dict[str, dict[str, Judgement]]:
    m = len(grid)
    return {reading.name: judge(metric_table(sweep_records[i * m:(i + 1) * m], spec.label))
            for i, reading in enumerate(readings)}


def run_readings(grid: Sequence[tuple[str, float]], spec: MethodSpec, store: Store, *,
                 readings: Sequence[Reading] = READINGS, workers: int | None = None,
                 progress: bool | None = None) -> ReadingsResult:
    """Run the grid under every reading (stored, resumable) and judge every claim per reading.

    Parameters
    ----------
    grid : sequence of (str, float)
        (bundle, ice mm).
    spec : MethodSpec
    store : Store
    readings : sequence of Reading
        Default :data:`READINGS`.
    workers : int, optional
        Local worker processes; the executor set by :func:`comparison.sweep.use_executor`
        (a cluster) takes precedence.
    progress : bool, optional
        Progress bar; default only on a terminal.
    """
    sweep = run_sweep(reading_tasks(grid, spec, readings), store, workers=workers,
                      progress=progress)
    return ReadingsResult(tuple(readings), tuple(grid), spec, sweep.records,
                          _judged(readings, grid, spec, sweep.records), sweep.n_run,
                          sweep.n_cached, sweep.wall_time_s)


def stored_readings(grid: Sequence[tuple[str, float]], specs: Sequence[MethodSpec], store: Store,
                    readings: Sequence[Reading] = READINGS) -> ReadingsResult | None:
    """The readings study as far as the store holds it: for the first spec whose runs under
    every reading are all stored, the judged result (nothing is run); else None."""
    for spec in specs:
        records = []
        for task in reading_tasks(grid, spec, readings):
            record = store.get(task.key)
            if record is None:
                break
            records.append(record)
        else:
            return ReadingsResult(tuple(readings), tuple(grid), spec, tuple(records),
                                  _judged(readings, grid, spec, records), 0, len(records), 0.0)
    return None


def _short(verdict: str) -> str:
    return verdict.replace(" (incomplete)", "")


@dataclass(frozen=True)
class Robustness:
    """How one claim's verdict moves across the readings.

    Attributes
    ----------
    number : str
        The claim.
    default : str
        Its verdict under docs/model.md's reading (the first one), "(incomplete)" dropped.
    changed : dict
        Reading name -> verdict, for every reading whose verdict differs from ``default``.
    """

    number: str
    default: str
    changed: Mapping[str, str]

    @property
    def kind(self) -> str:
        """"robust" (no reading changes the verdict), "hinges" (exactly one does), "depends"
        (several do) or "not evaluable" (not judged under docs/model.md's reading)."""
        if self.default == "not evaluable":
            return "not evaluable"
        return {0: "robust", 1: "hinges"}.get(len(self.changed), "depends")

    @property
    def statement(self) -> str:
        """One line for the table."""
        if self.kind == "not evaluable":
            return "not evaluable on this grid"
        if self.kind == "robust":
            return f"robust: {self.default} under every reading"
        if self.kind == "hinges":
            (name, verdict), = self.changed.items()
            return f"hinges on {name}: {verdict} there, {self.default} under every other reading"
        return (f"{self.default} by default; changes under "
                + ", ".join(f"{name} ({v})" for name, v in self.changed.items()))


def robustness(result: ReadingsResult) -> list[Robustness]:
    """Every claim's verdict across the readings, in claim order.

    A claim is robust when its verdict under every reading is the default reading's; it hinges
    on a reading when only that one changes the verdict.
    """
    default = result.readings[0].name
    out = []
    for number, _, _ in CLAIMS:
        base = _short(result.judged[default][number].verdict)
        changed = {r.name: _short(result.judged[r.name][number].verdict)
                   for r in result.readings[1:]}
        out.append(Robustness(number, base, {n: v for n, v in changed.items() if v != base}))
    return out
