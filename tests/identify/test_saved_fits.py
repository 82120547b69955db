"""Every saved fit reloads to its own predictions, in Python and in C: the fit's
output gain and offset (the sensor's scale, sign and zero) are saved with the
model (``Fit.deployable``: ``Series(model, Affine(gain, offset))``), for every
fit family, through ``fit -o``, ``fit --model auto`` and the sweep's ``fit``
task alike."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp import identify, sweep
from hystcomp.cli import main
from hystcomp.identify._common import shift
from test_capi import _Operator, capi_lib, capi_so, cc  # noqa: F401  (the fixtures)

DT = 1e-3
HYSTERESIS = [m for m, spec in identify.METHODS.items() if not spec.needs_dt]


def _recording(sign: float, offset: float, n: int = 2400):
    """A Bouc-Wen stage seen through a sensor of gain ``sign * 3`` and zero
    ``offset``: decaying sine sweeps (major and minor loops), a little noise."""
    rng = np.random.default_rng(4)
    t = np.arange(n)
    u = 1.8 + 1.5 * np.sin(2 * np.pi * t / 400) * np.linspace(1, 0.3, n)
    stage = hystcomp.BoucWen(1.0, 0.6, 0.4, 0.1)
    y = sign * 3.0 * stage.simulate(u) + offset + 1e-4 * rng.standard_normal(n)
    return u, y


def _reload_matches(fit, path, u):
    """The saved file's output for the fit's input equals fit.predict (its drift
    is 0 here), relative to the output's range."""
    model = hystcomp.load(path)
    want = fit.predict(u)
    got = model.simulate(shift(u, fit.delay))
    scale = np.ptp(want)
    assert np.abs(got - want).max() <= 1e-9 * scale, (fit.method, np.abs(got - want).max())
    return model, got


@pytest.mark.parametrize("method", HYSTERESIS)
@pytest.mark.parametrize(("sign", "offset"), [(-1.0, 0.0), (1.0, 1e6)])
def test_every_family_saves_a_model_that_reloads_to_its_predictions(
    method,
    sign,
    offset,
    tmp_path,
    capi_so,  # noqa: F811
):
    u, y = _recording(sign, offset)
    fit = identify.fit(method, u, y, DT, validation=0.25)
    # the inverse-play fit is a compensator: its input is the output y
    x, target = (y, u) if method == "inverse-play" else (u, y)
    path = tmp_path / "fit.json"
    hystcomp.save(fit.deployable, path)
    model, got = _reload_matches(fit, path, x)
    # against the recording: the saved model is as far from it as the fit said
    # (before, a sign flip made it 100 % off and an offset of 1e6 1.9e7 %)
    e = np.abs(got - target)[fit.warmup + fit.delay :].max() / np.ptp(target) * 100
    assert e < 10.0, (method, e)
    op = _Operator.load(capi_so, path)  # C runs the same file to the same outputs
    try:
        np.testing.assert_allclose(
            op.block(shift(x, fit.delay)), got, rtol=0, atol=1e-12 * np.ptp(got)
        )
    finally:
        op.free()


def test_cli_fit_and_sweep_save_the_deployable_model(tmp_path, capsys):
    u, y = _recording(-1.0, 1e6)
    rec = tmp_path / "stage.csv"
    np.savetxt(rec, np.column_stack([u, y]), delimiter=",", header="u,y", comments="")
    for model_arg in ("bouc-wen", "auto"):
        out = tmp_path / f"{model_arg}.json"
        assert main(["fit", str(rec), "--model", model_arg, "-o", str(out)]) == 0
        saved = hystcomp.load(out)
        assert saved.kind == "Series" and saved.blocks[-1].kind == "Affine"
        assert saved.meta["delay"] >= 0
    capsys.readouterr()
    row = sweep.fit(str(rec), method="bouc-wen", out_dir=str(tmp_path))
    fit = identify.fit("bouc-wen", u, y, None, validation=0.25, n=8, levels=20, order=2)
    _reload_matches(fit, row["model_file"], u)
