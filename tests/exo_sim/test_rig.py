"""The rig: the plant with its device and wearer, as the simulator and the experiment build it."""

import numpy as np
import numpy.testing as npt
import pytest

from exo_description.model import ALL_JOINTS
from exo_description.scenario import load_scenario
from exo_sim.plant import ExoPlant
from exo_sim.rig import build_rig, EmulatedPlant, Measurement

ACT = load_scenario('rehab').actuators_path
SPASTIC = load_scenario('rehab_spastic')


def test_without_device_or_wearer_the_rig_is_the_bare_plant():
    rig = build_rig(actuator_config=ACT)
    try:
        assert type(rig.plant) is ExoPlant and rig.sensing is None and not rig.emulated
    finally:
        rig.close()


def test_the_wearer_acts_once_per_step_whoever_prepares():
    rig = build_rig(actuator_config=ACT, device_config=SPASTIC.device_path,
                    wearer_config=SPASTIC.wearer_path, wearer_seed=3)
    calls = []
    wearer = rig.wearer
    original = wearer.torque

    def counted(q, qdot):
        calls.append(1)
        return original(q, qdot)
    wearer.torque = counted
    try:
        assert isinstance(rig.plant, EmulatedPlant) and rig.emulated
        for k in range(5):
            rig.plant.prepare()
            rig.plant.prepare()          # twice: still one evaluation for the step
            rig.plant.step([0.0] * 10)
        rig.plant.step([0.0] * 10)       # not prepared: the step does it
        assert len(calls) == 6
        assert len(rig.plant.wearer_torque) == len(ALL_JOINTS)
    finally:
        rig.close()


def test_the_same_seed_steps_the_same_rig():
    def run(seed):
        rig = build_rig(actuator_config=ACT, device_config=SPASTIC.device_path,
                        wearer_config=SPASTIC.wearer_path, wearer_seed=seed,
                        initial_positions={'left_ankle_fe': 0.1},
                        initial_velocities={'left_ankle_fe': 2.0})
        try:
            out = []
            for _ in range(200):
                st = rig.plant.state()
                out.append(rig.sensing.apply(st.q, st.qdot)[0])
                rig.plant.step([1.0] * 10)
            return np.array(out), rig.plant.state().q
        finally:
            rig.close()
    a, b = run(1), run(1)
    npt.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]


def test_measurement_stages_run_in_order():
    class Add:
        def __init__(self, v):
            self.v = v

        def apply(self, q, qdot):
            return [x + self.v for x in q], [x * self.v for x in qdot]
    m = Measurement(Add(1.0), None, Add(2.0))
    assert m.apply([0.0], [1.0]) == ([3.0], [2.0])


def test_a_bad_device_or_wearer_file_is_one_line(tmp_path):
    bad = tmp_path / 'device.yaml'
    bad.write_text('drives: {}\n')
    with pytest.raises(ValueError, match=r'^device_config: .*missing joint'):
        build_rig(actuator_config=ACT, device_config=bad)
    bad = tmp_path / 'wearer.yaml'
    bad.write_text('spastic_legs: [middle]\n')
    with pytest.raises(ValueError, match=r'^wearer_config: '):
        build_rig(actuator_config=ACT, wearer_config=bad)
