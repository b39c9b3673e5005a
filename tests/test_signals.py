"""The signals are defined once (legsim.result.SIGNALS): the recorder, the saved files, the docs'
table and the Gymnasium observation's names come from that table."""

import re
from pathlib import Path

import numpy as np

import legsim
from legsim.gym import QuadrupedEnv
from legsim.physics.engine import ACCUMULATORS, Recording, recording
from legsim.result import RECORDED, SIGNALS

DOCS = Path(__file__).resolve().parents[1] / "docs" / "signals.md"


def test_the_docs_table_is_the_signal_table():
    rows = re.findall(r"^\| `(\w+)` \| (\([^|]*\)) \| ([^|]+) \| (.+) \|$", DOCS.read_text(), re.M)
    documented = {
        name: (shape, unit.strip(), meaning.strip())
        for name, shape, unit, meaning in rows
        if name in SIGNALS or name.startswith(("joint_", "foot_", "soil_"))
    }
    assert documented == {name: (s.shape, s.unit, s.meaning) for name, s in SIGNALS.items()}


def test_the_recorder_holds_every_recorded_signal_in_its_shape():
    assert Recording._fields == ("states", *RECORDED, *ACCUMULATORS)
    rec = recording(5, 11, 4, 8, 3)
    sizes = {"n": 5, "L": 4, "J": 8, "S": 3}
    for name in RECORDED:
        sig = SIGNALS[name]
        array = getattr(rec, name)
        assert array.shape == tuple(sizes.get(d, d) for d in sig.dims) and array.dtype == np.dtype(sig.dtype), name


def test_a_run_saves_the_signals_of_the_table(make_config, tmp_path):
    r = legsim.simulate(make_config("simulation.duration=0.1"))
    assert set(r.signals) == {
        k
        for k in SIGNALS
        if not k.startswith(
            ("soil_frame", "posture_", "reflex_", "timing_", "adapt_", "balance_", "lookahead_", "heading_")
        )
        and k != "soil_region"
    }
    r.save(tmp_path)
    back = legsim.Result.load(tmp_path)
    assert set(back.signals) == set(r.signals)


def test_the_observation_names_are_signals():
    env = QuadrupedEnv(normalize_actions=False)
    obs, _ = env.reset(seed=0)
    assert len(env.observation_names) == obs.size == env.observation_space.shape[0]
    own = {"trunk_velocity_body", "trunk_angular_velocity_body"}
    for name in env.observation_names:
        assert name.split("[")[0] in SIGNALS or name.split("[")[0] in own, name
    J = env.robot.n_joints
    np.testing.assert_array_equal(obs[:J], env.data.qpos[env.robot.joint_qpos])
    assert env.observation_names[0] == f"joint_angle[{env.joint_names[0]}]"


def test_the_per_step_peak_penetration_is_the_saved_states_penetration():
    """With one sample per step, foot_penetration_peak (the engine's deepest at each step's start) is
    foot_penetration recomputed from the saved states; with coarser samples it is never below it."""
    import numpy as np

    fine = legsim.simulate(
        legsim.load_config(
            None, ["simulation.progress=false", "simulation.duration=0.5", "simulation.record_interval=0.0005"]
        )
    )
    np.testing.assert_allclose(fine.signals["foot_penetration_peak"], fine.foot_penetration, rtol=0, atol=1e-12)
    coarse = legsim.simulate(
        legsim.load_config(
            None, ["simulation.progress=false", "simulation.duration=0.5", "simulation.record_interval=0.005"]
        )
    )
    assert (coarse.signals["foot_penetration_peak"] >= coarse.foot_penetration - 1e-12).all()
    assert coarse.signals["foot_penetration_peak"].max() == fine.signals["foot_penetration_peak"].max()
