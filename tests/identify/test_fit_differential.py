"""fit_bouc_wen and fit_duhem: recovery of their own family from noise-free
records, the invertibility they keep, their command-line methods, and the
Bouc-Wen and Duhem models (and their inverses) in the closed loop."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from conftest import AYE, needs_aye
from hystcomp import ParameterError
from hystcomp.cli import main
from hystcomp.identify import fit, fit_bouc_wen, fit_duhem, load_recording


def _excitation(n=3000, dt=1e-3):
    """Sine sweeps of varying amplitude around 1.8 V: major and minor loops."""
    t = np.arange(n) * dt
    return 1.8 + 1.8 * np.sin(2 * np.pi * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 0.23 * t))


def _val_error(f, model_out, u):
    """Max error of the fit's prediction on the validation half, % of range."""
    half = u.size // 2
    pred = f.predict(u)[half:]
    want = model_out[half:]
    return np.abs(pred - want).max() / np.ptp(want) * 100


@pytest.mark.parametrize(
    ("d", "A", "beta", "gamma", "sign", "offset"),
    [(2.0, 1.2, 0.9, 0.3, 3.0, 5.0), (1.6, 0.8, 0.2, 0.9, -0.5, -1.0)],
)
def test_bouc_wen_recovers_its_own_model(d, A, beta, gamma, sign, offset):
    u = _excitation()
    true = hystcomp.BoucWen(d, A, beta, gamma)
    y = sign * true.simulate(u) + offset
    f = fit_bouc_wen(u, y, validation=0.5, delay=0)
    assert f.val_e_max < 0.05 and _val_error(f, y, u) < 0.05
    # the model in recorded units, sign and offset apart
    s = f.info["output_gain"]
    assert s == np.sign(sign)
    want = np.array([abs(sign) * d, abs(sign) * A, beta, gamma])
    got = np.array([f.model.d, f.model.A, f.model.beta, f.model.gamma])
    assert np.allclose(got, want, rtol=1e-3, atol=1e-4)
    f.model.inverse()  # invertible: d > A max(1, 2 beta / (beta + gamma))


def test_bouc_wen_invertible_keeps_the_slope_condition():
    # data from a model that is not invertible (d < A max(1, 2 beta / (beta + gamma)) = 1.5)
    u = _excitation(2000)
    y = hystcomp.BoucWen(1.3, 1.0, 0.75, 0.25).simulate(u)
    kept = fit_bouc_wen(u, y, delay=0, starts=1)
    m = kept.model
    assert m.d > m.A * max(1.0, 2 * m.beta / (m.beta + m.gamma))
    m.inverse()
    free = fit_bouc_wen(u, y, delay=0, starts=1, invertible=False)
    assert free.e_rms < kept.e_rms  # the constraint costs accuracy here
    with pytest.raises(ParameterError, match="^invertible"):
        fit_bouc_wen(u, y, invertible="yes")
    with pytest.raises(ParameterError, match="^starts"):
        fit_bouc_wen(u, y, starts=0)


@pytest.mark.parametrize(("alpha", "a", "b", "sign"), [(2.0, 1.0, 0.7, 2.0), (6.0, 0.5, 0.9, -1.0)])
def test_duhem_recovers_its_own_model(alpha, a, b, sign):
    u = _excitation()
    true = hystcomp.Duhem(alpha, [0.3, a], [b], initial=0.3)
    y = sign * true.simulate(u)
    f = fit_duhem(u, y, validation=0.5, delay=0)
    assert f.val_e_max < 0.05 and _val_error(f, y, u) < 0.05
    scale = abs(sign)
    assert f.model.alpha == pytest.approx(alpha, rel=1e-3)
    assert np.allclose(f.model.f, scale * np.array([0.3, a]), rtol=1e-3, atol=1e-4)
    assert np.allclose(f.model.g, [scale * b], rtol=1e-3)
    f.model.inverse()


def test_duhem_polynomial_fit_has_a_range_and_an_inverse():
    u = _excitation(2000)
    true = hystcomp.Duhem(3.0, [0.0, 1.0, 0.05], [0.8, 0.02], u_range=(-1, 4))
    y = true.simulate(u)
    f = fit_duhem(u, y, f_degree=2, g_degree=1, validation=0.5, delay=0)
    assert f.val_e_max < 0.05
    lo, hi = f.model.u_range
    assert lo <= min(0.0, u.min()) and hi >= u.max()
    inv = f.model.inverse()
    back = inv.simulate(f.model.simulate(u))
    assert np.abs(back - u).max() / np.ptp(u) < 1e-8


def test_delay_is_estimated():
    u = _excitation(2400)
    y = hystcomp.Duhem(2.0, [0.0, 1.0], [0.7]).simulate(u)
    y = np.r_[np.full(3, y[0]), y[:-3]]  # the sensor 3 samples late
    f = fit_duhem(u, y, max_delay=5, starts=1)
    assert f.delay == 3
    assert len(f.info["delay_costs"]) == 6


@pytest.mark.parametrize("method", ["bouc-wen", "duhem"])
def test_cli_fit_method(method, tmp_path, capsys):
    u = _excitation(1500)
    y = 2.0 * hystcomp.BoucWen(2.0, 1.2, 0.9, 0.3).simulate(u) + 1.0
    rec = tmp_path / "rec.csv"
    np.savetxt(rec, np.column_stack([u, y]), delimiter=",", header="u,y", comments="")
    out = tmp_path / "m.json"
    assert main(["fit", str(rec), "--model", method, "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"{method} fit of") and "validation" in text
    model = hystcomp.load(out)
    assert model.kind == ("BoucWen" if method == "bouc-wen" else "Duhem")
    # the table runs the same fit as the function
    direct = (fit_bouc_wen if method == "bouc-wen" else fit_duhem)(u, y, validation=0.3)
    table = fit(method, u, y, validation=0.3, n=8, levels=9)
    assert table.model == direct.model


def _loop_parts():
    dt = 1e-4
    G = hystcomp.DiscreteTF([0.0, 0.1], [1.0, -0.9], dt)
    pid = hystcomp.PID(0.5, 0.02, 0.0, dt)
    t = np.arange(4000) * dt
    r = 1.5 + np.sin(2 * np.pi * 10 * t)
    return G, pid, r


@pytest.mark.parametrize(
    "H",
    [
        hystcomp.BoucWen(2.0, 1.2, 0.9, 0.3),
        hystcomp.Duhem(2.0, [0.0, 1.0], [0.7]),
        hystcomp.Duhem(1.5, [0.1, 1.0, 0.02, -0.005], [0.9, 0.0, 0.02], u_range=(-3, 3)),
    ],
)
def test_closed_loop_with_the_model_and_its_inverse(H):
    """The plant's hysteresis H, and H^-1 as the compensator: the loop then sees
    H(H^-1(v)) = v, so it runs as the loop of G alone (an independent run)."""
    G, pid, r = _loop_parts()
    linear = hystcomp.simulate_loop(G, r, pid)
    comp = hystcomp.simulate_loop(hystcomp.Cascade(H, G), r, pid, feedforward=H.inverse())
    assert np.abs(comp.y - linear.y).max() < 1e-9 * np.ptp(r)
    bare = hystcomp.simulate_loop(hystcomp.Cascade(H, G), r, pid)
    assert np.abs(bare.y - linear.y).max() > 5e-3 * np.ptp(r)  # without it, H shows
    # the stepper runs the same loop in blocks
    lp = hystcomp.LoopStepper(hystcomp.Cascade(H, G), pid, feedforward=H.inverse())
    y1, _, _ = lp.run(r[:1500])
    y2, _, _ = lp.run(r[1500:])
    assert np.array_equal(np.r_[y1, y2], comp.y)


def test_closed_loop_names_a_command_outside_u_range():
    G, pid, r = _loop_parts()
    H = hystcomp.Duhem(1.5, [0.1, 1.0, 0.02, -0.005], [0.9, 0.0, 0.02], u_range=(-3, 3))
    with pytest.raises(ParameterError, match="outside its input range") as info:
        hystcomp.simulate_loop(hystcomp.Cascade(H, G), 3 * r, pid)
    assert "outside u_range" in str(info.value)
    assert info.value.sample > 0


@needs_aye
def test_duhem_fit_on_recorded_first_half_predicts_second_half():
    """The figures docs/identification.md gives, with a small margin."""
    r = load_recording(AYE / "Model_Vi_Do.dat", u=0, y=4, dt=1 / 200)
    f = fit_duhem(r.u, r.y, validation=0.5)
    assert f.delay == 4
    assert f.val_e_rms < 0.90 and f.val_e_max < 2.0
