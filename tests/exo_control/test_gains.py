"""Tests of exo_control.gains: the installed controllers.yaml is Table 3, the per-joint
override layering, gains_for, and the error messages for bad files and requests."""

import math
import os

import pytest
import yaml

from exo_control import gains as gm
from exo_control import laws
from exo_control.gains import GainsError, gains_for, load_gains
from exo_description import model
from exo_description.model import ACTUATED_JOINTS

# Table 3 of the paper, columns 1..5 = hip_aa, hip_ei, hip_fe, knee_fe, ankle_fe.
TABLE3 = {
    'alpha': (1, 1, 1, 1, 10),
    'Kp': (20, 20, 15, 10, 50),
    'Ki': (1, 1, 10, 15, 50),
    'sigma1': (10, 10, 20, 40, 80),
    'sigma2': (15, 10, 40, 20, 50),
}
TAU_MAX = (120, 120, 120, 120, 80)
# The paper's Table 3 columns (D-H joints 1..5), written out independently of the model.
JOINT_TYPES = ('hip_aa', 'hip_ei', 'hip_fe', 'knee_fe', 'ankle_fe')


@pytest.fixture(scope='module')
def table():
    return load_gains()


@pytest.fixture(scope='module')
def default_doc():
    with open(gm.default_gains_path(), encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def write(tmp_path, doc, name='gains.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc) if not isinstance(doc, str) else doc)
    return path


def modified(doc, edit):
    doc = yaml.safe_load(yaml.safe_dump(doc))       # deep copy
    edit(doc)
    return doc


def test_joint_names_are_the_models(table, default_doc):
    """The gains file's columns are the model's per-leg actuated joints in Table 3's order, its
    joints the model's actuated joints; gains.py keeps no copy of either."""
    assert model.ACTUATED_LEG_JOINTS == JOINT_TYPES
    assert tuple(default_doc['columns']) == JOINT_TYPES
    assert tuple(table) == model.ACTUATED_JOINTS
    assert set(default_doc['joints']) == set(model.ACTUATED_JOINTS)
    assert gm.ACTUATED_JOINTS is model.ACTUATED_JOINTS
    assert gm.ACTUATED_LEG_JOINTS is model.ACTUATED_LEG_JOINTS
    assert not hasattr(gm, 'JOINT_TYPES')


def test_parameter_keys_are_the_laws_declaration():
    for name, law in laws.CONTROLLERS.items():
        assert gm.parameter_keys(name) == law.gain_keys()
        # every searched gain is a declared key, and every key gets its gain_<key> parameter
        assert set(law.search_space) <= set(law.gain_keys()), name
        assert sorted(law.gain_parameters().values()) == sorted(law.gain_keys())
        assert all(p == 'gain_' + k.lower() for p, k in law.gain_parameters().items())
    assert laws.MFC.gain_parameters()['gain_kp'] == 'Kp'
    assert laws.TDE2.gain_parameters()['gain_m_bar'] == 'm_bar'
    assert laws.NFTSMC.gain_parameters()['gain_lambda'] == 'lambda'


def test_default_path_is_installed_share_file():
    path = gm.default_gains_path()
    assert path.endswith(os.path.join('share', 'exo_control', 'config', 'controllers.yaml'))
    assert os.path.isfile(path)


def test_default_yaml_is_table3(table):
    assert tuple(table) == ACTUATED_JOINTS
    for joint, row in table.items():
        col = JOINT_TYPES.index(joint.split('_', 1)[1])
        for key, values in TABLE3.items():
            assert row[key] == values[col], (joint, key)
            assert type(row[key]) is float
        assert row['tau_max'] == TAU_MAX[col]
        assert (row['p'], row['l'], row['phi'], row['lambda']) == (5, 3, 1.8, 1)
        assert row['E'] == 5.0 and row['E_hat0'] == 0.0
        assert (row['E_hat_max'], row['leakage'], row['dead_zone']) == (math.inf, 0.0, 0.0)
        t2 = row['tde2']
        assert t2['gamma'] == 5.0 / 3.0 and t2['phi'] == 1.8 and t2['E_hat0'] == 0.0
        assert t2['m_bar'] > 0.0 and t2['sigma1'] > 0.0 and t2['sigma2'] > 0.0
        assert (t2['E_hat_max'], t2['leakage'], t2['dead_zone']) == (math.inf, 0.0, 0.0)
    for jt in JOINT_TYPES:
        assert table[f'left_{jt}'] == table[f'right_{jt}']
    assert [table[f'left_{jt}']['tde2']['m_bar'] for jt in JOINT_TYPES] == [0.5, 0.2, 0.5,
                                                                              0.2, 0.05]


def test_load_returns_fresh_dicts(table):
    again = load_gains()
    again['left_hip_aa']['Kp'] = -1.0
    again['left_hip_aa']['tde2']['m_bar'] = -1.0
    assert again['right_hip_aa']['Kp'] == 20.0
    assert load_gains()['left_hip_aa']['tde2']['m_bar'] == 0.5
    assert table['left_hip_aa']['Kp'] == 20.0


@pytest.mark.parametrize('name', ['mfc', 'nftsmc', 'mfanftsmc', 'tde2'])
def test_gains_for_builds_every_joint(table, name):
    for joint in ACTUATED_JOINTS:
        g = gains_for(name, joint, table)
        assert isinstance(g, laws.CONTROLLERS[name].gains_type)
        assert g.tau_max == table[joint]['tau_max']
        assert g.gamma == 5.0 / 3.0
        laws.make_controller(name, g)


def test_gains_for_values(table):
    g = gains_for('mfanftsmc', 'right_ankle_fe', table)
    assert g == laws.MFANFTSMCGains(alpha=10.0, sigma1=80.0, sigma2=50.0, phi=1.8, p=5.0,
                                    l=3.0, lam=1.0, E_hat0=0.0, tau_max=80.0)
    assert gains_for('mfc', 'left_knee_fe', table) == laws.MFCGains(
        alpha=1.0, Kp=10.0, Ki=15.0, sigma1=40.0, sigma2=20.0, phi=1.8, p=5.0, l=3.0,
        tau_max=120.0)
    assert gains_for('nftsmc', 'left_hip_ei', table).E == 5.0
    t2 = gains_for('tde2', 'left_hip_fe', table)
    assert (t2.m_bar, t2.sigma1, t2.sigma2, t2.lam, t2.tau_max) == (0.5, 1.0, 0.1, 10.0, 120.0)


def test_gains_for_overrides(table):
    g = gains_for('mfanftsmc', 'left_hip_aa', table, {'lambda': 2.0, 'E_hat_max': 50})
    assert g.lam == 2.0 and g.E_hat_max == 50.0 and g.sigma1 == 10.0
    assert gains_for('tde2', 'left_hip_aa', table, {'m_bar': 0.3}).m_bar == 0.3
    with pytest.raises(GainsError, match=r"left_hip_aa: nftsmc: unknown override 'Kp'"):
        gains_for('nftsmc', 'left_hip_aa', table, {'Kp': 3.0})
    with pytest.raises(GainsError, match=r"parameter 'E' must be a number, got 'big'"):
        gains_for('nftsmc', 'left_hip_aa', table, {'E': 'big'})
    with pytest.raises(GainsError, match=r"left_hip_aa: mfc: alpha must be > 0"):
        gains_for('mfc', 'left_hip_aa', table, {'alpha': 0.0})


def test_gains_for_unknown_names(table):
    with pytest.raises(GainsError, match=r"unknown controller 'pid' \(known: mfc, nftsmc"):
        gains_for('pid', 'left_hip_aa', table)
    with pytest.raises(GainsError, match=r"unknown joint 'left_ankle_aa' \(known: left_hip_aa"):
        gains_for('mfc', 'left_ankle_aa', table)
    with pytest.raises(GainsError, match=r"left_hip_aa: mfc: missing parameter 'Kp'"):
        gains_for('mfc', 'left_hip_aa', {'left_hip_aa': {'alpha': 1.0}})
    assert issubclass(GainsError, ValueError)


def test_parameter_keys():
    assert gm.parameter_keys('nftsmc') == ('alpha', 'sigma1', 'sigma2', 'phi', 'p', 'l',
                                           'lambda', 'E', 'tau_max')
    assert 'm_bar' in gm.parameter_keys('tde2') and 'gamma' in gm.parameter_keys('tde2')
    with pytest.raises(GainsError, match='unknown controller'):
        gm.parameter_keys('nope')


def test_per_joint_override_in_file(tmp_path, default_doc):
    def edit(doc):
        doc['joints']['left_knee_fe'] = {'Kp': 12.0, 'tde2': {'m_bar': 0.3}}
        doc['defaults']['E'] = 7.5
    t = load_gains(write(tmp_path, modified(default_doc, edit)))
    assert t['left_knee_fe']['Kp'] == 12.0 and t['right_knee_fe']['Kp'] == 10.0
    assert t['left_knee_fe']['Ki'] == 15.0
    assert t['left_knee_fe']['tde2']['m_bar'] == 0.3
    assert t['left_knee_fe']['tde2']['sigma2'] == 0.1          # merged, not replaced
    assert t['right_knee_fe']['tde2']['m_bar'] == 0.2
    assert all(row['E'] == 7.5 for row in t.values())
    assert gains_for('mfc', 'left_knee_fe', t).Kp == 12.0


def test_column_value_overrides_default_and_section_overrides_shared(tmp_path, default_doc):
    def edit(doc):
        doc['columns']['hip_fe']['phi'] = 1.9
        doc['columns']['hip_fe']['mfanftsmc'] = {'lambda': 3.0}
    t = load_gains(write(tmp_path, modified(default_doc, edit)))
    assert t['left_hip_fe']['phi'] == 1.9 and t['left_knee_fe']['phi'] == 1.8
    assert gains_for('mfanftsmc', 'left_hip_fe', t).lam == 3.0
    assert gains_for('nftsmc', 'left_hip_fe', t).lam == 1.0
    assert gains_for('tde2', 'left_hip_fe', t).phi == 1.8      # tde2's own phi


@pytest.mark.parametrize('edit, match', [
    (lambda d: d['columns']['hip_aa'].update(Kp='abc'),
     r"columns\.hip_aa\.Kp: must be a number, got 'abc'"),
    (lambda d: d['columns']['hip_aa'].update(Kp='1e-3'),
     r"columns\.hip_aa\.Kp: must be a number, got '1e-3'"),
    (lambda d: d['defaults'].update(phi=True), r'defaults\.phi: must be a number, got True'),
    (lambda d: d['columns']['knee_fe'].update(Kpp=1.0),
     r"columns\.knee_fe: unknown parameter 'Kpp'"),
    (lambda d: d['defaults']['tde2'].update(Kp=1.0),
     r"defaults\.tde2: unknown parameter 'Kp' for tde2"),
    (lambda d: d['defaults'].update(tde2=3.0), r'defaults\.tde2: must be a mapping'),
    (lambda d: d['defaults']['tde2'].update(m_bar='x'),
     r"defaults\.tde2\.m_bar: must be a number"),
    (lambda d: d['columns'].update(ankle_aa={'alpha': 1.0}),
     r"columns: unknown joint type 'ankle_aa'"),
    (lambda d: d['columns'].pop('knee_fe'), r"columns: missing joint type 'knee_fe'"),
    (lambda d: d['joints'].pop('right_ankle_fe'), r"joints: missing joint 'right_ankle_fe'"),
    (lambda d: d['joints'].update(left_ankle_aa={}), r"joints: unknown joint 'left_ankle_aa'"),
    (lambda d: d['joints'].update(left_hip_aa=[1, 2]), r'joints\.left_hip_aa: must be a mapping'),
    (lambda d: d.update(gains={}), r"unknown top-level key 'gains'"),
    (lambda d: d.update(version=2), r'version must be 1, got 2'),
    (lambda d: d.pop('joints'), r'joints must be a mapping, got None'),
])
def test_bad_file_content(tmp_path, default_doc, edit, match):
    path = write(tmp_path, modified(default_doc, edit))
    with pytest.raises(GainsError, match=match) as info:
        load_gains(path)
    assert str(path) in str(info.value) and '\n' not in str(info.value)


def test_missing_parameter_and_rejected_value(tmp_path, default_doc):
    def drop_tau(doc):
        for col in doc['columns'].values():
            col.pop('tau_max')
    t = load_gains(write(tmp_path, modified(default_doc, drop_tau)))
    with pytest.raises(GainsError, match=r"left_hip_aa: mfc: missing parameter 'tau_max'"):
        gains_for('mfc', 'left_hip_aa', t)

    def bad_alpha(doc):
        doc['joints']['right_hip_ei'] = {'alpha': 0}
    t = load_gains(write(tmp_path, modified(default_doc, bad_alpha), 'b.yaml'))
    with pytest.raises(GainsError, match=r"right_hip_ei: mfanftsmc: alpha must be > 0"):
        gains_for('mfanftsmc', 'right_hip_ei', t)
    gains_for('mfanftsmc', 'left_hip_ei', t)

    def printed_exponent(doc):               # the paper's l/p = 0.6 is rejected
        doc['defaults'].update(p=3, l=5)
    t = load_gains(write(tmp_path, modified(default_doc, printed_exponent), 'c.yaml'))
    with pytest.raises(GainsError, match=r'p/l must satisfy 1 < p/l < 2'):
        gains_for('nftsmc', 'left_hip_aa', t)


def test_unreadable_files(tmp_path):
    with pytest.raises(GainsError, match=r'cannot read'):
        load_gains(tmp_path / 'missing.yaml')
    with pytest.raises(GainsError, match=r'invalid YAML at line \d+ \('):
        load_gains(write(tmp_path, 'defaults:\n  p: [1, 2\n', 'bad.yaml'))
    with pytest.raises(GainsError, match=r'must be a mapping with keys'):
        load_gains(write(tmp_path, '- 1\n- 2\n', 'list.yaml'))
    with pytest.raises(GainsError, match=r'must be a mapping with keys'):
        load_gains(write(tmp_path, '', 'empty.yaml'))
