"""Scenarios: the installed ones, their files, the gain sets, and one-line errors."""

import pytest

from exo_description import scenario as sc
from exo_gait.gait import load_gait_config
from exo_sim.actuators import load_actuator_config


def test_installed_scenarios_and_default():
    assert sc.scenario_names() == ('paper', 'rehab', 'rehab_device', 'rehab_spastic')
    assert sc.DEFAULT_SCENARIO == 'rehab'
    assert sc.load_scenario().name == 'rehab'
    assert sc.load_scenario('').name == 'rehab'


@pytest.mark.parametrize('name', ['paper', 'rehab', 'rehab_device', 'rehab_spastic'])
def test_each_scenario_loads_its_files(name):
    s = sc.load_scenario(name)
    assert s.path.name == f'{name}.yaml' and s.description
    params, switch = load_gait_config(s.gait_path)
    drives = load_actuator_config(s.actuators_path)
    # the paper's switch, unchanged in every scenario: A = 1.2, S = 1.5, T0 = 1 s, eq. (25)
    assert (switch['amplitude'], switch['time_scale'], switch['transient'],
            switch['blend']) == (1.2, 1.5, 1.0, 'printed')
    # torque limits unchanged: 120 / 120 / 80 N m
    limits = {j: d.torque_limit for j, d in drives.drives.items()}
    assert all(limits[f'{side}_{j}'] == 120.0 for side in ('left', 'right')
               for j in ('hip_aa', 'hip_ei', 'hip_fe', 'knee_fe'))
    assert limits['left_ankle_fe'] == limits['right_ankle_fe'] == 80.0
    # the device and the wearer: only in the scenarios named after them
    assert (s.device_path is not None) == (name in ('rehab_device', 'rehab_spastic'))
    assert (s.wearer_path is not None) == (name == 'rehab_spastic')
    if s.device_path is not None:
        from exo_sim.device import load_device_config
        assert load_device_config(s.device_path).drives['left_knee_fe'].delay_cycles == 3
    if s.wearer_path is not None:
        from exo_sim.wearer import load_wearer_config
        assert load_wearer_config(s.wearer_path).spastic_legs == ('left',)
    if name == 'paper':
        assert s.gain_set == 'table3'
        assert (params.period, params.speed) == (0.6, 0.95)
        assert drives.drives['left_hip_fe'].viscous == 120.0
    else:
        assert s.gain_set == 'tuned'
        assert params.period == 2.4 and 0.2 <= params.speed <= 0.5
        assert [drives.drives[f'left_{j}'].viscous
                for j in ('hip_aa', 'hip_ei', 'hip_fe', 'knee_fe', 'ankle_fe')] == \
            [20.0, 20.0, 20.0, 8.0, 1.5]


def test_gain_sets():
    paper, rehab = sc.load_scenario('paper'), sc.load_scenario('rehab')
    assert paper.gains_path('mfc') == sc.table3_gains_path()
    assert paper.gains_path('mfc').name == 'controllers.yaml'
    for law in ('mfc', 'nftsmc', 'mfanftsmc', 'tde2'):
        path = rehab.gains_path(law)
        assert path == sc.tuned_gains_path('rehab', law) and path.is_file()
    with pytest.raises(sc.ScenarioError) as err:
        rehab.gains_path('no_such_law')
    text = str(err.value)
    assert '\n' not in text and 'no_such_law' in text and 'exo_control tune' in text


def test_unknown_scenario_is_one_line_naming_the_known_ones():
    with pytest.raises(sc.ScenarioError) as err:
        sc.load_scenario('fast_walk')
    assert str(err.value) == ("unknown scenario 'fast_walk' (known: paper, rehab, rehab_device, "
                              "rehab_spastic)")


def _write(tmp_path, text, name='mine.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


GOOD = """version: 1
name: mine
description: a test scenario
gait: {package: exo_gait, file: config/gait.yaml}
actuators: {package: exo_sim, file: config/actuators.yaml}
gains: table3
"""


def test_a_scenario_file_by_path(tmp_path):
    s = sc.load_scenario(_write(tmp_path, GOOD))
    assert s.name == 'mine' and s.gain_set == 'table3'
    assert s.gait_path.name == 'gait.yaml'
    assert s.device_path is None and s.wearer_path is None
    s = sc.load_scenario(_write(tmp_path, GOOD + 'device: {package: exo_sim, file: '
                                'config/device_rehab.yaml}\n'))
    assert s.device_path.name == 'device_rehab.yaml' and s.wearer_path is None


@pytest.mark.parametrize('change, word', [
    (('version: 1', 'version: 2'), 'version must be 1'),
    (('name: mine', 'name: other'), "must equal the file name 'mine'"),
    (('gains: table3', 'gains: best'), 'gains must be one of table3, tuned'),
    (('gains: table3', 'gains: table3\nspeed: 1'), "unknown key 'speed'"),
    (('gains: table3', 'gains: table3\ndevice: {package: exo_sim, file: config/none.yaml}'),
     'device: '),
    (('gains: table3', 'gains: table3\nwearer: config/wearer_spastic.yaml'),
     'wearer must be {package: NAME, file: RELATIVE/PATH}'),
    (('description: a test scenario\n', ''), "missing key 'description'"),
    (('config/gait.yaml', 'config/none.yaml'), 'gait: '),
    (('{package: exo_sim, file: config/actuators.yaml}', 'actuators.yaml'),
     'actuators must be {package: NAME, file: RELATIVE/PATH}'),
    (('package: exo_sim', 'package: no_such_pkg'), 'package no_such_pkg is not installed'),
])
def test_bad_scenario_files(tmp_path, change, word):
    path = _write(tmp_path, GOOD.replace(*change))
    with pytest.raises(sc.ScenarioError) as err:
        sc.load_scenario(path)
    assert word in str(err.value) and '\n' not in str(err.value)


def test_not_yaml_is_one_line(tmp_path):
    path = _write(tmp_path, 'version: [1\n')
    with pytest.raises(sc.ScenarioError) as err:
        sc.load_scenario(path)
    assert 'mine.yaml' in str(err.value)
