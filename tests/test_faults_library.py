"""The library keeps the CLI's promises (issue 23): one validation layer for both.

Every run bound the CLI refuses (exit 2) is refused by the API with a ValueError of the same
text, before any run starts; bad types and huge numbers are ValueErrors too, never a
MemoryError, OverflowError, TypeError or a run that never ends.  Every study applies the bounds
to its whole batch before its first run.
"""

import pytest

from comparison import compare, simulate
from comparison.engines import MethodSpec
from comparison.store import Store
from comparison.studies.adequacy import run_adequacy
from comparison.studies.readings import run_readings
from comparison.studies.reproduction import run_reproduction
from comparison.studies.stability import run_stability
from comparison.agreement import Tolerances
from comparison.sweep import plan, run_sweep
from reference.scene import preset
from tests.conftest import run_cli




def _cli_error(capsys, *argv) -> str:
    code, _, err = run_cli(capsys, *argv)
    assert code == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    prefix = f"spacer-xcheck {argv[0]}: error: "
    assert err.startswith(prefix), err
    return err[len(prefix):].rstrip("\n")


SPAN_BIG = {"model.formulation": "span", "span.segments": 1000}

CLI_BOUNDS = [
    (["simulate", "--bundle", "quad", "--t-end", "1e9"], dict(bundle="quad", t_end=1e9)),
    (["simulate", "--bundle", "twin", "--t-end", "1e-300"], dict(bundle="twin", t_end=1e-300)),
    (["simulate", "--bundle", "twin", "--t-end", "-1"], dict(bundle="twin", t_end=-1.0)),
    (["simulate", "--bundle", "twin", "--engine", "multibody", "--t-end", "1e9"],
     dict(bundle="twin", engine="multibody", t_end=1e9)),
    (["simulate", "--bundle", "twin", "--engine", "multibody", "--method", "RK44", "--step",
      "1e-12", "--t-end", "1"],
     dict(bundle="twin", engine="multibody", method="RK44", step=1e-12, t_end=1.0)),
    (["simulate", "--bundle", "twin", "--engine", "multibody", "--method", "RK44", "--step",
      "1e-7"], dict(bundle="twin", engine="multibody", method="RK44", step=1e-7)),
    (["simulate", "--bundle", "twin", "--engine", "multibody", "--method", "DOPRI5", "--step",
      "1e-3", "--t-end", "1"],
     dict(bundle="twin", engine="multibody", method="DOPRI5", step=1e-3, t_end=1.0)),
    (["simulate", "--bundle", "quad", "--set", "model.formulation=span", "--set",
      "span.segments=1000", "--t-end", "500"], dict(bundle="quad", changes=SPAN_BIG, t_end=500.0)),
    (["simulate", "--bundle", "twin", "--timeout", "-5", "--t-end", "1"],
     dict(bundle="twin", timeout=-5.0, t_end=1.0)),
    (["simulate", "--bundle", "twin", "--rtol", "inf", "--t-end", "1"],
     dict(bundle="twin", rtol=float("inf"), t_end=1.0)),
]


@pytest.mark.parametrize("argv,kwargs", CLI_BOUNDS,
                         ids=["huge", "tiny", "negative", "huge-mb", "tiny-step",
                              "default-end-steps", "step-adaptive", "big-output", "timeout",
                              "rtol"])
def test_every_cli_bound_is_the_same_valueerror_in_the_api(capsys, counted_runs, argv, kwargs):
    message = _cli_error(capsys, *argv)
    with pytest.raises(ValueError) as caught:
        simulate(**kwargs)
    assert str(caught.value) == message
    assert counted_runs == []


def test_compare_refuses_the_cli_bounds_with_the_same_text(capsys, counted_runs):
    message = _cli_error(capsys, "compare", "--bundle", "twin", "--t-end", "1e9")
    with pytest.raises(ValueError) as caught:
        compare(bundle="twin", t_end=1e9)
    assert str(caught.value) == message
    assert counted_runs == []


def test_compare_refuses_different_end_times_as_the_cli_does(capsys, counted_runs):
    message = _cli_error(capsys, "compare", "--bundle", "twin", "--method",
                         "reference:LSODA,t_end=0.2", "--method", "reference:Radau,t_end=0.4")
    specs = [MethodSpec("reference", "LSODA", {"t_end": 0.2}),
             MethodSpec("reference", "Radau", {"t_end": 0.4})]
    with pytest.raises(ValueError) as caught:
        compare(methods=specs, bundle="twin")
    assert str(caught.value) == message
    assert counted_runs == []


def test_compare_refuses_runs_made_to_different_end_times():
    a = simulate(bundle="twin", ice_mm=10, t_end=0.1)
    b = simulate(bundle="twin", ice_mm=10, method="Radau", t_end=0.2)
    with pytest.raises(ValueError, match="different times"):
        compare(a, b)


@pytest.mark.parametrize("kwargs,name", [
    (dict(t_end=10 ** 400), "t_end"),
    (dict(rtol=10 ** 400), "rtol"),
    (dict(t_end="soon"), "t_end"),
    (dict(t_end=None), "t_end"),
    (dict(t_end=[1.0]), "t_end"),
    (dict(timeout=True), "timeout"),
    (dict(ice_mm=10 ** 400), "ice"),
    (dict(ice_mm="thick"), "ice"),
    (dict(changes={"ice.density": 10 ** 400}), "ice.density"),
    (dict(changes={"span.segments": 10 ** 5000}), "span.segments"),
    (dict(changes={"spacer.positions": (10 ** 400,)}), "spacer.positions"),
], ids=["t_end-overflow", "rtol-overflow", "t_end-str", "t_end-none", "t_end-list",
        "timeout-bool", "ice-overflow", "ice-str", "key-overflow", "segments-5000-digits",
        "position-overflow"])
def test_bad_types_and_huge_numbers_are_a_valueerror_naming_the_argument(counted_runs, kwargs,
                                                                         name):
    with pytest.raises(ValueError) as caught:
        simulate(bundle="twin", **kwargs)
    assert name in str(caught.value), caught.value
    assert len(str(caught.value)) < 400, "the message must not print a huge number in full"
    assert counted_runs == []


# ----------------------------------------------------------------------------- studies

def test_run_sweep_refuses_a_batch_beyond_the_bounds_before_its_first_run(tmp_path, counted_runs):
    good = MethodSpec("reference", "LSODA", {"t_end": 0.1})
    bad = MethodSpec("multibody", "RK44", {"t_end": 1.0, "step": 1e-12})
    tasks = plan([preset("twin")], [good, bad])
    with pytest.raises(ValueError, match="steps"):
        run_sweep(tasks, Store(tmp_path), workers=1, progress=False)
    assert counted_runs == []


@pytest.mark.parametrize("workers", [0, -1, 99999999999, 2.5, "4", True])
def test_run_sweep_refuses_a_bad_worker_count_as_the_cli_does(tmp_path, capsys, counted_runs,
                                                              workers):
    tasks = plan([preset("twin")], [MethodSpec("reference", "LSODA", {"t_end": 0.1})])
    with pytest.raises(ValueError, match="workers") as caught:
        run_sweep(tasks, Store(tmp_path), workers=workers, progress=False)
    if isinstance(workers, int) and not isinstance(workers, bool):
        message = _cli_error(capsys, "sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01",
                             "--t-end", "0.1", "--workers", str(workers), "--out", str(tmp_path))
        assert message == str(caught.value)
    assert counted_runs == []


@pytest.mark.parametrize("flag,kwargs", [
    ("--span-t-end=1e9", dict(span_t_end=1e9)),
    ("--lumped-t-end=1e-9", dict(lumped_t_end=1e-9)),
    ("--span-t-end=-1", dict(span_t_end=-1.0)),
    ("--segments=6", dict(segments=6)),
    ("--check-segments=2", dict(check_segments=2)),
    ("--segments=4000", dict(segments=4000)),
    ("--check-segments=100000", dict(check_segments=100000)),
    ("--timeout=-1", dict(timeout=-1.0)),
], ids=["span-t-end", "lumped-t-end", "negative", "segments", "check-segments",
        "segments-output", "check-segments-output", "timeout"])
def test_adequacy_applies_every_bound_before_its_first_run(tmp_path, capsys, counted_runs, flag,
                                                           kwargs):
    message = _cli_error(capsys, "adequacy", "--bundles", "twin", "--thicknesses", "30",
                         flag, "--workers", "1", "--no-progress", "--out", str(tmp_path / "o"))
    with pytest.raises(ValueError) as caught:
        run_adequacy(("twin",), (30.0,), store=Store(tmp_path / "s"), workers=1,
                     progress=False, **kwargs)
    assert str(caught.value) == message
    assert counted_runs == []


def test_the_other_studies_refuse_the_bounds_before_their_first_run(tmp_path, counted_runs):
    huge = MethodSpec("reference", "LSODA", {"t_end": 1e9})
    store = Store(tmp_path)
    with pytest.raises(ValueError, match="t_end"):
        run_reproduction([("twin", 10.0)], [huge], store, Tolerances(), workers=1,
                         progress=False)
    with pytest.raises(ValueError, match="t_end"):
        run_readings([("twin", 10.0)], huge, store, workers=1, progress=False)
    with pytest.raises(ValueError, match="t_end"):
        run_stability("twin", t_end=1e9, store=store, workers=1, progress=False)
    with pytest.raises(ValueError, match="workers"):
        run_stability("twin", t_end=0.3, store=store, workers=0, progress=False)
    assert counted_runs == []


def test_a_span_run_at_a_memory_limit_is_a_failed_status_not_a_traceback(capsys, monkeypatch):
    """The LU factorisation failing to allocate (as at a memory limit; here made to fail)
    stops the run with a status naming it; the CLI exits 3 with one line.  Radau's span runs
    factorise banded (reference.span_banded), its other uses with SuperLU: both fail here."""
    import scipy.integrate._ivp.radau as radau

    from reference.span_banded import BandedJacobian

    def no_memory(*args, **kwargs):
        raise MemoryError("SuperLU: not enough memory")

    monkeypatch.setattr(radau, "splu", no_memory)
    monkeypatch.setattr(BandedJacobian, "factor", no_memory)
    code, out, err = run_cli(capsys, "simulate", "--bundle", "twin", "--set",
                             "model.formulation=span", "--set", "span.segments=8",
                             "--t-end", "0.05")
    assert code == 3, err
    assert "Traceback" not in err and "out of memory" in err and err.count("\n") == 1
    run = simulate(bundle="twin", changes={"model.formulation": "span", "span.segments": 8},
                   t_end=0.05)
    assert run.status == "solver_stopped" and "out of memory" in run.message
