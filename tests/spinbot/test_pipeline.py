"""Simulated Spinbot data, the sheet's least squares, the CLI and the figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.cli import main
from robolearn.errors import ParameterError
from robolearn.simulate import Noise, SimulationConfig, min_jerk, point_to_point_reference, simulate
from robolearn.spinbot import (
    closed_form_torques,
    fit_sheet_model,
    load_dataset,
    simulate_spinbot,
)
from robolearn.spinbot.model import WORKSPACE


@pytest.fixture(scope="module")
def clean():
    return simulate_spinbot(SimulationConfig(2000, seed=11), m1=0.7, m2=1.3, g=9.5)


@pytest.mark.parametrize("integrator", ["RK4", "Euler"])
def test_noise_free_data_satisfy_the_closed_form(integrator):
    ds = simulate_spinbot(SimulationConfig(3000, seed=2, integrator=integrator))
    cf = closed_form_torques(ds.q, ds.dq, ds.ddq)
    assert np.max(np.abs(cf - ds.u)) <= 1e-9 * max(1.0, np.max(np.abs(ds.u)))
    # Real movement happened on every joint, inside the generous joint ranges.
    assert np.all(np.ptp(ds.q, axis=0) > 0.05)
    assert np.all(np.abs(ds.q[:, [0, 2]]) < 10)


def test_u_is_pd_plus_gravity_compensation_tracking(clean):
    # The controller tracks: the robot stays near the workspace box.
    lo, hi = WORKSPACE[:, 0] - 0.1, WORKSPACE[:, 1] + 0.1
    assert np.all((clean.q >= lo) & (clean.q <= hi))
    # At rest, the gravity compensation force (m1 + m2) g is what u1 carries on average.
    assert np.mean(clean.u[:, 0]) == pytest.approx(2.0 * 9.5, rel=0.05)


def test_same_seed_same_data_other_seed_other_data():
    a, b, c = (simulate_spinbot(SimulationConfig(300, seed=s)) for s in (5, 5, 6))
    np.testing.assert_array_equal(a.u, b.u)
    assert not np.allclose(a.u, c.u)


def test_min_jerk_boundary_conditions():
    p, dp, ddp = min_jerk(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(p, [0, 0.5, 1])
    np.testing.assert_allclose(dp[[0, 2]], 0, atol=1e-15)
    np.testing.assert_allclose(ddp, 0, atol=1e-12)
    q, dq, _ = point_to_point_reference(2000, 500.0, WORKSPACE, np.random.default_rng(0))
    assert np.all((q >= WORKSPACE[:, 0] - 1e-12) & (q <= WORKSPACE[:, 1] + 1e-12))
    np.testing.assert_allclose(np.diff(q, axis=0) * 500, 0.5 * (dq[1:] + dq[:-1]), atol=1e-3)


def test_noise_free_identification_recovers_the_truth(clean):
    fit = fit_sheet_model(clean)
    phys = fit.physical_
    assert phys["m1"] == pytest.approx(0.7, rel=1e-6)
    assert phys["m2"] == pytest.approx(1.3, rel=1e-6)
    assert phys["g"] == pytest.approx(9.5, rel=1e-6)
    assert fit.plausible_ and np.all(fit.nmse_ < 1e-12)


def test_confidence_intervals_cover_the_truth_over_seeds():
    truth = {"m1": 0.5, "m2": 1.5, "g": 9.81}
    hits = {k: 0 for k in truth}
    seeds = range(20)
    for seed in seeds:
        ds = simulate_spinbot(SimulationConfig(400, seed=seed, noise=Noise(u=0.5)))
        ci = fit_sheet_model(ds).confidence_intervals()
        for k, v in truth.items():
            hits[k] += ci[k][0] <= v <= ci[k][1]
    # 95% intervals: each parameter covered in at least 16 of 20 runs (P(fail) < 2%).
    assert all(h >= 16 for h in hits.values()), hits


def test_course_data_reproduces_the_known_result(course_data_path):
    fit = fit_sheet_model(load_dataset(course_data_path))
    np.testing.assert_allclose(fit.coef_, [1.5767, 1.6497, 15.0951], atol=5e-5)
    assert fit.physical_["m1"] == pytest.approx(-0.073, abs=5e-4)
    assert fit.physical_["g"] == pytest.approx(9.574, abs=5e-4)
    assert not fit.plausible_ and "m1" in fit.violations_[0]


def test_friction_breaks_the_sheet_model():
    clean = fit_sheet_model(simulate_spinbot(SimulationConfig(2000, seed=3)))
    rough = fit_sheet_model(simulate_spinbot(SimulationConfig(2000, seed=3, viscous=2.0, coulomb=1.0)))
    assert np.all(clean.nmse_ < 1e-12)
    assert np.max(rough.nmse_) > 1e-3


def test_estimated_derivatives_track_the_true_ones():
    true = simulate_spinbot(SimulationConfig(3000, seed=4))
    est = simulate_spinbot(SimulationConfig(3000, seed=4, noise=Noise(q=1e-5), estimate_derivatives=True))
    inner = slice(20, -20)
    scale = np.std(true.dq, axis=0)
    assert np.all(np.sqrt(np.mean((est.dq - true.dq)[inner] ** 2, axis=0)) < 0.05 * scale)


def test_generic_simulator_validates_its_arguments():
    with pytest.raises(ParameterError, match="^samples"):
        simulate("spinbot", SimulationConfig(1))
    with pytest.raises(ParameterError, match="^workspace"):
        simulate("spinbot", SimulationConfig(10, workspace=[[0, 1]]))
    with pytest.raises(ParameterError, match="^noise u"):
        Noise(u=-1)
    with pytest.raises(ParameterError, match="^integrator"):
        simulate("spinbot", SimulationConfig(10, integrator="RK45"))
    with pytest.raises(ParameterError, match="^savgol_window"):
        simulate("spinbot", SimulationConfig(10, estimate_derivatives=True, savgol_window=20))


# --- CLI -------------------------------------------------------------------------------------


def test_cli_simulate_identify_round_trip(tmp_path, capsys):
    for fmt in ("txt", "csv", "npz"):
        out = tmp_path / f"d.{fmt}"
        assert main(["spinbot", "simulate", "--samples", "200", "--seed", "9", "--m1", "0.8",
                     "--out", str(out), "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["samples"] == 200 and summary["files"] == [str(out)]
        assert main(["spinbot", "identify", str(out), "--json"]) == 0
        res = json.loads(capsys.readouterr().out)
        assert res["m1"] == pytest.approx(0.8, rel=1e-6) and res["plausible"] is True
        assert set(res) >= {"theta", "m1", "m2", "g", "std_errors", "rmse", "nmse",
                            "condition_number", "plausible", "warnings"}


def test_cli_same_seed_same_bytes(tmp_path):
    for name in ("a", "b"):
        main(["spinbot", "simulate", "--samples", "100", "--seed", "1", "--noise-u", "0.1",
              "--out", str(tmp_path / f"{name}.npz"), "-q"])
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


def test_cli_course_data_flags_implausible(course_data_path, capsys):
    assert main(["spinbot", "identify", str(course_data_path), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["plausible"] is False and res["warnings"]
    np.testing.assert_allclose(res["theta"], [1.5767, 1.6497, 15.0951], atol=5e-5)


def test_cli_evaluate_writes_figures(tmp_path, capsys):
    data = tmp_path / "d.txt"
    main(["spinbot", "simulate", "--samples", "300", "--noise-u", "0.2", "--out", str(data), "-q"])
    capsys.readouterr()
    assert main(["spinbot", "evaluate", str(data), "--out", str(tmp_path / "fig"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    for stem in ("prediction_train", "prediction_test", "residuals_train", "residuals_test"):
        for ext in ("png", "pdf"):
            path = tmp_path / "fig" / f"spinbot_{stem}.{ext}"
            assert path.stat().st_size > 1000
    assert len(res["nmse_test"]) == 3


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["spinbot", "identify", "missing.txt"], "missing.txt"),
        (["spinbot", "simulate", "--samples", "0", "--out", "x.txt"], "samples"),
        (["spinbot", "simulate", "--m2", "0", "--out", "x.txt"], "m2"),
        (["spinbot", "simulate", "--viscous", "a,b", "--out", "x.txt"], "--viscous"),
        (["spinbot", "simulate", "--samples", "10", "--viscous", "1,2", "--out", "x.txt"],
         "viscous"),
        (["spinbot", "evaluate", "x.txt"], "--out"),
    ],
)
def test_cli_errors_are_one_line_exit_2(tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err
    assert "Traceback" not in err


def test_cli_bad_file_names_the_line(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(" ".join(["1"] * 4) for _ in range(11)))
    assert main(["spinbot", "identify", str(bad)]) == 2
    assert "expected 12 channels" in capsys.readouterr().err


def test_generic_simulator_uses_the_models_workspace():
    """spinbot.xml declares its target box, so q3 never crosses the spin axis."""
    from robolearn.mjcf import compile_spec, load_spec
    from robolearn.simulate import default_workspace

    np.testing.assert_array_equal(default_workspace(compile_spec(load_spec("spinbot"))), WORKSPACE)
    ds = simulate("spinbot", SimulationConfig(1500, viscous=0.3, coulomb=0.5, seed=2))
    assert np.all(ds.q[:, 2] > 0.25) and np.all(np.isfinite(ds.ddq))
    assert np.max(np.abs(ds.ddq)) < 200


def test_residuals_of_30_samples_are_a_qq_plot_not_a_histogram(tmp_path, monkeypatch):
    """Issue 30: Figure 1's residual histograms on 30 samples were mostly single counts."""
    from matplotlib.patches import Rectangle

    import robolearn.spinbot.evaluate as ev
    from robolearn.spinbot import course_dataset

    ds = course_dataset().subset(slice(70, 100))
    captured = {}
    real = ev.save_figure
    monkeypatch.setattr(ev, "save_figure",
                        lambda fig, path: captured.setdefault("fig", fig) and real(fig, path))
    ev.plot_residuals(ds, np.zeros_like(ds.u), tmp_path, "r", "residuals")
    fig = captured["fig"]
    qq = [ax for ax in fig.axes if ax.get_title().startswith("QQ plot")]
    assert qq and qq[0].get_title() == "QQ plot (30 samples)"
    side = fig.axes[1::2]
    assert len(side) == 3
    for ax, j in zip(side, range(3), strict=True):
        assert not [p for p in ax.patches if isinstance(p, Rectangle)]  # no histogram bars
        dots = ax.get_lines()[0]
        assert len(dots.get_xdata()) == 30
        assert np.all(np.diff(dots.get_ydata()) >= 0)  # sorted residuals against normal quantiles
        assert np.sort(ds.u[:, j]) == pytest.approx(dots.get_ydata())


def test_course_recording_misfit_is_named_model_error_and_the_rule_is_stated(course_data_path, capsys):
    """Issue 30: identify on the course's recording blamed contacts or joint limits, and the
    report printed a Python boolean ("plausible: False") with no rule."""
    assert main(["spinbot", "identify", str(course_data_path)]) == 0
    out = capsys.readouterr()
    warning = [line for line in out.err.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and "course's own recording" in warning[0] and "model error" in warning[0]
    assert "m1 < 0" in warning[0] and "contacts, joint limits or constraints in the data" not in warning[0]
    last = out.out.strip().splitlines()[-1]
    assert last == ("  IMPLAUSIBLE estimate (plausible: m1 >= 0, m2 >= 0 and g within 5% of 9.81 m/s^2, "
                    "with features of full rank and a finite fit)")
    assert "True" not in out.out and "False" not in out.out


def test_other_data_keeps_the_generic_misfit_causes(tmp_path, capsys):
    from robolearn.identification.truth import MISFIT_CAUSES
    from robolearn.spinbot import course_dataset, is_course_recording, save_dataset

    course = course_dataset()
    other = course.replace(u=course.u * 1.01)
    assert is_course_recording(course) and not is_course_recording(other)
    save_dataset(other, tmp_path / "other.txt")
    assert main(["spinbot", "identify", str(tmp_path / "other.txt")]) == 0
    err = capsys.readouterr().err
    assert MISFIT_CAUSES in err and "course's own recording" not in err
