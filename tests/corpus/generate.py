"""Regenerate tests/corpus/model_files: valid seeds of every model kind plus the
hostile cases. Run from the repository root: ``python tests/corpus/generate.py``.

Naming: ``valid_*.json`` must load and survive save/load unchanged; every other
file must raise hystcomp.ModelFileError. Cases found by the fuzz harness are
added by hand as ``bad_found_*.json`` (kept after the fix, as regressions).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import hystcomp
from hystcomp.stages import HystereticStage, RepetitiveStage, repetitive_stage

OUT = Path(__file__).parent / "model_files"


def seeds() -> dict[str, hystcomp.Model]:
    st = repetitive_stage()
    pre = hystcomp.Preisach.gaussian(6, 0.0, 10.0, output_range=50.0, hysteresis_percent=12.0)
    recorded = pre.stepper()
    recorded.simulate([3.0, 8.0, 5.0, 7.0])
    return {
        "play": hystcomp.Play(0.25, initial=0.1),
        "pi_shan_leang": st.H,
        "pi_offset_initial": hystcomp.PrandtlIshlinskii(
            [0.0, 0.5, 1.0],
            [0.3, 0.2, 0.1],
            k=0.8,
            g0=-1.5,
            g1=0.2,
            offset=0.4,
            initial=[0.0, 0.1, -0.2],
        ),
        "inverse_play": hystcomp.InversePlay.exponential(5, 0.2, 0.05, 0.5, k=1.1, g0=0.9),
        "preisach_cell": pre,
        "preisach_relay_positive": hystcomp.Preisach(
            np.tril(np.ones((4, 4))), -1.0, 1.0, density="relay", initial="positive", strict=True
        ),
        "preisach_recorded_state": hystcomp.Preisach(
            pre.weights, 0.0, 10.0, initial=recorded.state, capacity=64, tolerance=1e-3
        ),
        "preisach_inverse": pre.inverse(),
        "discrete_tf": st.G,
        "pid": st.paper_pid(),
        "pid_limits": hystcomp.PID(0.1, 0.01, 0.0, 1e-4, limits=(None, 5.0)),
        "rc": hystcomp.RepetitiveControl.with_cutoff(400, 1.5, 250.0, 1e-4, m1=6, m2=1),
        "cascade": st.plant,
        "cascade_preisach": hystcomp.Cascade(pre, st.G),
        "stage_hysteretic": HystereticStage(
            hystcomp.Preisach.gaussian(5, -5.0, 5.0, 50.0, 12.0, initial="demagnetized"),
            2e-4,
            noise_rms=0.01,
            seed=3,
            input_range=(-5.0, 5.0),
            initialization=[0.0, 5.0, -4.0, 3.0, 0.0],
            dynamics=hystcomp.DiscreteTF([0.0, 0.5], [1.0, -0.5], 2e-4),
        ),
        "ilc": hystcomp.IterativeControl(0.8, decay_from=20, input_range=(-5.0, 5.0)),
        "stage_repetitive": RepetitiveStage(
            noise_rms=0.001, seed=2, initialization=[0.0, 2.0, -2.0, 1.0, 0.0], sensor_gain=0.02
        ),
    }


def _doc(kind: str, **params) -> dict:
    return {"schema": 1, "kind": kind, "params": params}


def _pid() -> dict:
    return _doc("PID", kp=1, ki=0, kd=0, dt=1e-4)


def hostile() -> dict[str, str | bytes]:
    play = json.dumps(_doc("Play", r=0.1))
    pi = hystcomp.PrandtlIshlinskii([0.1, 0.2], [0.5, 0.5]).to_dict()
    cases: dict[str, str | bytes] = {
        "empty": "",
        "whitespace": " \n\t ",
        "not_json": "this is not a model file",
        "bom": "\ufeff" + play,
        "utf16": play.encode("utf-16"),
        "invalid_utf8": b'{"schema": 1, "kind": "Pl\xffay", "params": {"r": 0.1}}',
        "nul_byte": play[:20] + "\x00" + play[20:],
        "truncated_half": play[: len(play) // 2],
        "truncated_one_byte": play[:-1],
        "trailing_garbage": play + "x",
        "two_documents": play + play,
        "top_list": "[" + play + "]",
        "top_string": json.dumps(play),
        "top_number": "1",
        "top_null": "null",
        "deep_arrays": "[" * 3000 + "]" * 3000,
        "deep_objects": '{"a":' * 3000 + "1" + "}" * 3000,
        "deep_unclosed": "[" * 5000,
        "deep_33": "[" * 33 + "]" * 33,
        "deep_in_params": json.dumps(_doc("Play", r=0.1)).replace(
            "0.1", "[" * 40 + "0.1" + "]" * 40
        ),
        "nan": play.replace("0.1", "NaN"),
        "infinity": play.replace("0.1", "Infinity"),
        "minus_infinity": play.replace("0.1", "-Infinity"),
        "overflow_float": play.replace("0.1", "1e999"),
        "overflow_int": play.replace("0.1", "1" + "0" * 400),
        "int_5000_digits": play.replace("0.1", "7" * 5000),
        "duplicate_top_key": play.replace('"schema": 1', '"schema": 1, "schema": 1'),
        "duplicate_param": play.replace('"r": 0.1', '"r": 0.1, "r": 0.2'),
        "duplicate_nested": json.dumps(repetitive_stage().plant.to_dict()).replace(
            '"kind": "DiscreteTF"', '"kind": "DiscreteTF", "kind": "DiscreteTF"'
        ),
        "schema_0": play.replace('"schema": 1', '"schema": 0'),
        "schema_2": play.replace('"schema": 1', '"schema": 2'),
        "schema_string": play.replace('"schema": 1', '"schema": "1"'),
        "schema_float": play.replace('"schema": 1', '"schema": 1.0'),
        "schema_true": play.replace('"schema": 1', '"schema": true'),
        "schema_missing": play.replace('"schema": 1, ', ""),
        "kind_unknown": play.replace('"Play"', '"Backlash"'),
        "kind_lowercase": play.replace('"Play"', '"play"'),
        "kind_base_class": play.replace('"Play"', '"Model"'),
        "kind_number": play.replace('"Play"', "3"),
        "kind_null": play.replace('"Play"', "null"),
        "kind_list": play.replace('"Play"', '["Play"]'),
        "params_list": json.dumps({"schema": 1, "kind": "Play", "params": [0.1]}),
        "params_list_pi": json.dumps(
            {"schema": 1, "kind": "PrandtlIshlinskii", "params": [[0.1], [1.0]]}
        ),
        "top_tuple": json.dumps([1, "Play", {"r": 0.1}]),
        "forward_tuple": json.dumps(
            _doc(
                "PreisachInverse",
                forward=[1, "Preisach", {"weights": [[1]], "u_min": 0, "u_max": 1}],
            )
        ),
        "forward_params_list": json.dumps(
            _doc(
                "PreisachInverse",
                forward={"schema": 1, "kind": "Preisach", "params": [[[1]], 0, 1]},
            )
        ),
        "params_null": json.dumps({"schema": 1, "kind": "Play", "params": None}),
        "params_missing": json.dumps({"schema": 1, "kind": "Play"}),
        "param_unknown": json.dumps(_doc("Play", r=0.1, colour="red")),
        "param_missing": json.dumps(_doc("Play")),
        "extra_top_key": json.dumps({**json.loads(play), "comment": "hi"}),
        "play_negative_r": json.dumps(_doc("Play", r=-1.0)),
        "play_r_string": json.dumps(_doc("Play", r="0.1")),
        "play_r_bool": json.dumps(_doc("Play", r=True)),
        "pi_unsorted": json.dumps({**pi, "params": {**pi["params"], "thresholds": [0.2, 0.1]}}),
        "pi_length_mismatch": json.dumps({**pi, "params": {**pi["params"], "weights": [1.0]}}),
        "pi_empty": json.dumps({**pi, "params": {**pi["params"], "thresholds": [], "weights": []}}),
        "pi_2d_thresholds": json.dumps(
            {**pi, "params": {**pi["params"], "thresholds": [[0.1, 0.2]]}}
        ),
        "pi_g0_zero": json.dumps({**pi, "params": {**pi["params"], "g0": 0}}),
        "pi_bad_initial": json.dumps({**pi, "params": {**pi["params"], "initial": [0.0]}}),
        "pi_object_in_array": json.dumps({**pi, "params": {**pi["params"], "weights": [{}, 1]}}),
        "preisach_not_square": json.dumps(
            _doc("Preisach", weights=[[1, 0, 0], [1, 1, 0]], u_min=0, u_max=1)
        ),
        "preisach_ragged": json.dumps(_doc("Preisach", weights=[[1], [1, 1, 0]], u_min=0, u_max=1)),
        "preisach_upper_triangle": json.dumps(
            _doc("Preisach", weights=[[1, 1], [1, 1]], u_min=0, u_max=1)
        ),
        "preisach_negative_weight": json.dumps(
            _doc("Preisach", weights=[[1, 0], [-1, 1]], u_min=0, u_max=1)
        ),
        "preisach_3d": json.dumps(_doc("Preisach", weights=[[[1]]], u_min=0, u_max=1)),
        "preisach_range_reversed": json.dumps(_doc("Preisach", weights=[[1]], u_min=1, u_max=0)),
        "preisach_capacity_huge": json.dumps(
            _doc("Preisach", weights=[[1]], u_min=0, u_max=1, capacity=10**12)
        ),
        "preisach_bad_density": json.dumps(
            _doc("Preisach", weights=[[1]], u_min=0, u_max=1, density="smooth")
        ),
        "preisach_bad_initial_state": json.dumps(
            _doc("Preisach", weights=[[1]], u_min=0, u_max=1, initial=[1, 2, 3])
        ),
        "preisach_strict_null": json.dumps(
            _doc("Preisach", weights=[[1]], u_min=0, u_max=1, strict=None)
        ),
        "preisach_density_null": json.dumps(
            _doc("Preisach", weights=[[1]], u_min=0, u_max=1, density=None)
        ),
        "preisach_initial_null": json.dumps(
            _doc("Preisach", weights=[[1]], u_min=0, u_max=1, initial=None)
        ),
        "preisach_strict_int": json.dumps(
            _doc("Preisach", weights=[[1]], u_min=0, u_max=1, strict=1)
        ),
        "preisach_inverse_of_play": json.dumps(_doc("PreisachInverse", forward=json.loads(play))),
        "preisach_inverse_of_number": json.dumps(_doc("PreisachInverse", forward=3)),
        "tf_den0_zero": json.dumps(_doc("DiscreteTF", num=[0, 1], den=[0, 1], dt=1e-4)),
        "tf_dt_denormal": json.dumps(_doc("DiscreteTF", num=[0, 1], den=[1], dt=5e-324)),
        "pid_dt_huge": json.dumps(_doc("PID", kp=1, ki=0, kd=0, dt=1e300)),
        "tf_dt_negative": json.dumps(_doc("DiscreteTF", num=[0, 1], den=[1], dt=-1)),
        "pid_limits_reversed": json.dumps(_doc("PID", kp=1, ki=0, kd=0, dt=1e-4, limits=[1, 0])),
        "pid_limits_scalar": json.dumps(_doc("PID", kp=1, ki=0, kd=0, dt=1e-4, limits=5)),
        "pid_limits_strings": json.dumps(_doc("PID", kp=1, ki=0, kd=0, dt=1e-4, limits=["a", "b"])),
        "rc_period_too_large": json.dumps(
            _doc("RepetitiveControl", period=2**40, k_rc=1, q=[0.5, -0.5])
        ),
        "rc_period_float": json.dumps(
            _doc("RepetitiveControl", period=100.5, k_rc=1, q=[0.5, -0.5])
        ),
        "rc_dt_zero": json.dumps(
            _doc("RepetitiveControl", period=100, k_rc=1, q=[0.5, -0.5], dt=0.0)
        ),
        "rc_q_unstable": json.dumps(_doc("RepetitiveControl", period=100, k_rc=1, q=[0.5, -1.0])),
        "rc_q_three": json.dumps(_doc("RepetitiveControl", period=100, k_rc=1, q=[0.5, -0.5, 0])),
        "cascade_h_linear": json.dumps(
            _doc("Cascade", H=repetitive_stage().G.to_dict(), G=repetitive_stage().G.to_dict())
        ),
        "cascade_g_string": json.dumps(_doc("Cascade", H=json.loads(play), G="G")),
        "stage_hysteresis_linear": json.dumps(
            _doc("HystereticStage", hysteresis=repetitive_stage().G.to_dict(), dt=1e-4)
        ),
        "stage_hysteresis_stage": json.dumps(
            _doc(
                "HystereticStage",
                hysteresis=_doc("HystereticStage", hysteresis=json.loads(play), dt=1e-4),
                dt=1e-4,
            )
        ),
        "stage_init_out_of_range": json.dumps(
            _doc(
                "HystereticStage",
                hysteresis=json.loads(play),
                dt=1e-4,
                initialization=[0, 9],
                input_range=[-5, 5],
            )
        ),
        "stage_dt_zero": json.dumps(_doc("HystereticStage", hysteresis=json.loads(play), dt=0)),
        "stage_units_number": json.dumps(
            _doc("HystereticStage", hysteresis=json.loads(play), dt=1, units=3)
        ),
        "stage_repetitive_gain_string": json.dumps(
            _doc("RepetitiveStage", initialization=[0.0], sensor_gain="0.015")
        ),
        "stage_repetitive_gain_nan": json.dumps(
            _doc("RepetitiveStage", initialization=[0.0], sensor_gain=0.0)
        ).replace("0.0}", "NaN}"),
        "ilc_rho_negative": json.dumps(_doc("IterativeControl", rho=-0.1)),
        "ilc_decay_zero": json.dumps(_doc("IterativeControl", rho=0.1, decay_from=0)),
        "ilc_range_reversed": json.dumps(_doc("IterativeControl", rho=0.1, input_range=[1, 0])),
        "controller_feedforward_empty": json.dumps(
            _doc("Controller", pid=_pid(), dt=1e-4, feedforward=[])
        ),
        "controller_feedforward_string": json.dumps(
            _doc("Controller", pid=_pid(), dt=1e-4, feedforward="0.1")
        ),
        "controller_preview_past_alone": json.dumps(
            _doc("Controller", pid=_pid(), dt=1e-4, preview_past=2)
        ),
        "controller_preview_past_too_many": json.dumps(
            _doc("Controller", pid=_pid(), dt=1e-4, preview_taps=[1.0, 0.5], preview_past=2)
        ),
        "controller_damping_play": json.dumps(
            _doc("Controller", pid=_pid(), dt=1e-4, damping=[json.loads(play)])
        ),
        "controller_damping_dt": json.dumps(
            _doc(
                "Controller",
                pid=_pid(),
                dt=1e-4,
                damping=[hystcomp.Biquad.low_pass(500.0, 0.5, -0.3, 2e-4).to_dict()],
            )
        ),
        "cascade_nested": json.dumps(
            _doc("Cascade", H=repetitive_stage().plant.to_dict(), G=repetitive_stage().G.to_dict())
        ),
    }
    return cases


def examples() -> dict[str, hystcomp.Model]:
    """The seeds that model classes bring themselves: a class with a
    ``_corpus_examples()`` classmethod (name -> instance) adds its valid files
    here, so a new model kind needs no edit of this file."""
    from hystcomp.io._model import registry

    out: dict[str, hystcomp.Model] = {}
    for cls in registry().values():
        make = getattr(cls, "_corpus_examples", None)
        if make is not None and "_corpus_examples" in vars(cls):
            out.update(make())
    return out


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, model in {**seeds(), **examples()}.items():
        hystcomp.save(model, OUT / f"valid_{name}.json")
    for name, text in hostile().items():
        data = text if isinstance(text, bytes) else text.encode("utf-8")
        (OUT / f"bad_{name}.json").write_bytes(data)


if __name__ == "__main__":
    main()
