"""Run metrics: the true-state errors and the TDE error, against hand-computed cases."""

import numpy as np
import numpy.testing as npt
import pytest

from exo_control.laws import FIELDS, MFC, MFCGains, TDE2, TDE2Gains
from exo_control.metrics import run_metrics, tde_error_metrics
from exo_description.model import ACTUATED_JOINTS

DT = 1e-3
COL = {name: i for i, name in enumerate(FIELDS)}


def records(q_d, q, tau, f_hat, qdot=None):
    rec = np.zeros((len(q), len(FIELDS)))
    rec[:, COL['q_d']] = q_d
    rec[:, COL['q']] = q
    rec[:, COL['e']] = np.asarray(q_d) - np.asarray(q)
    rec[:, COL['tau']] = tau
    rec[:, COL['F_hat']] = f_hat
    if qdot is not None:
        rec[:, COL['qdot']] = qdot
    return rec


def test_tde_error_by_hand():
    mfc = MFC(MFCGains(alpha=2.0, Kp=1.0, Ki=1.0, sigma1=1.0, sigma2=1.0, phi=1.8, p=5.0,
                       l=3.0, tau_max=100.0), dt=DT)
    tde2 = TDE2(TDE2Gains(m_bar=0.5, sigma1=1.0, sigma2=0.5, phi=1.8, gamma=1.5, lam=1.0,
                          E_hat0=0.0, tau_max=100.0), dt=DT)
    qdot = np.array([0.0, 0.1, 0.3, 0.4])
    tau = np.array([1.0, 2.0, -1.0, 0.0])
    f_hat = np.array([0.0, 0.5, -3.0, 9.9])
    rec = records([0.0] * 4, [0.0] * 4, tau, f_hat)
    got = tde_error_metrics({'a': mfc, 'b': tde2, 'c': tde2},
                            {'a': rec, 'b': rec, 'c': rec[:1]},
                            {'a': qdot, 'b': qdot, 'c': qdot[:1]}, field_names=FIELDS)
    # mfc: needed_k = qdot_{k+1} - 2 tau_k = [0.1 - 2, 0.3 - 4, 0.4 + 2]; minus F_hat; / alpha
    err = (np.array([-1.9, -3.7, 2.4]) - f_hat[:3]) / 2.0
    assert got['a'] == pytest.approx({'rms_Nm': np.sqrt(np.mean(err ** 2)),
                                      'max_Nm': np.abs(err).max()})
    # tde2: needed_k = (qdot_{k+1} - qdot_k)/dt - tau_k/0.5; minus F_hat; times M_bar
    err = (np.array([100.0 - 2.0, 200.0 - 4.0, 100.0 + 2.0]) - f_hat[:3]) * 0.5
    assert got['b'] == pytest.approx({'rms_Nm': np.sqrt(np.mean(err ** 2)),
                                      'max_Nm': np.abs(err).max()})
    assert got['c'] is None   # one step: no next state


def test_errors_of_the_true_state_when_the_controllers_read_another():
    n = 5
    q_d = np.linspace(0.0, 0.4, n)
    measured = q_d - 0.01            # what the law saw
    true = q_d - 0.002               # what the joint did
    recs = {j: records(q_d, measured, np.zeros(n), np.zeros(n)) for j in ACTUATED_JOINTS}
    seen = run_metrics(recs, DT, field_names=FIELDS)
    real = run_metrics(recs, DT, field_names=FIELDS,
                       true_q={j: true for j in ACTUATED_JOINTS})
    knee = 'left_knee_fe'
    assert seen['joints'][knee]['max_abs_e'] == pytest.approx(0.01)
    assert real['joints'][knee]['max_abs_e'] == pytest.approx(0.002)
    # the feet follow the true angles too: smaller errors, same shape
    for side in ('left', 'right'):
        npt.assert_array_less(real['feet'][side]['max_abs_m'],
                              np.array(seen['feet'][side]['max_abs_m']) + 1e-15)
    # without true_q (or with the recorded angles as the truth) nothing changes
    same = run_metrics(recs, DT, field_names=FIELDS,
                       true_q={j: measured for j in ACTUATED_JOINTS})
    assert same == seen


def test_tde_error_after_a_live_gain_change_uses_the_new_gains():
    import dataclasses
    gains = MFCGains(alpha=2.0, Kp=1.0, Ki=1.0, sigma1=1.0, sigma2=1.0, phi=1.8, p=5.0, l=3.0,
                     tau_max=100.0)
    mfc = MFC(gains, dt=DT)
    qdot = np.array([0.0, 0.1, 0.3, 0.4, 0.2])
    tau = np.array([1.0, 2.0, -1.0, 0.0, 5.0])
    f_hat = np.array([0.0, 0.5, -3.0, 9.9, 0.0])
    rec = {'a': records([0.0] * 5, [0.0] * 5, tau, f_hat)}
    # alpha 2 for steps 0-1, then 4 from step 2 on (the last step has no next state)
    changed = dataclasses.replace(gains, alpha=4.0)
    got = tde_error_metrics({'a': mfc}, rec, {'a': qdot}, field_names=FIELDS,
                            retunes={'a': [(2, changed)]})
    needed = np.array([0.1 - 2 * 1.0, 0.3 - 2 * 2.0, 0.4 - 4 * -1.0, 0.2 - 4 * 0.0])
    err = (needed - f_hat[:4]) / np.array([2.0, 2.0, 4.0, 4.0])
    assert got['a'] == pytest.approx({'rms_Nm': np.sqrt(np.mean(err ** 2)),
                                      'max_Nm': np.abs(err).max()})
    assert mfc.gains is gains   # the controller that ran is not retuned
    # no change (or a change to equal gains) is the start gains throughout
    plain = tde_error_metrics({'a': mfc}, rec, {'a': qdot}, field_names=FIELDS)
    assert tde_error_metrics({'a': mfc}, rec, {'a': qdot}, field_names=FIELDS,
                             retunes={'a': [(1, gains)]}) == plain
    assert got != plain
    # a change at step 0 applies throughout; one after the last step changes nothing
    at0 = tde_error_metrics({'a': mfc}, rec, {'a': qdot}, field_names=FIELDS,
                            retunes={'a': [(0, changed)]})
    assert at0 == tde_error_metrics({'a': MFC(changed, dt=DT)}, rec, {'a': qdot},
                                    field_names=FIELDS)
    assert tde_error_metrics({'a': mfc}, rec, {'a': qdot}, field_names=FIELDS,
                             retunes={'a': [(9, changed)]}) == plain
    with pytest.raises(ValueError, match=r'retunes: a: steps \[3, 1\] are not in increasing'):
        tde_error_metrics({'a': mfc}, rec, {'a': qdot}, field_names=FIELDS,
                          retunes={'a': [(3, changed), (1, gains)]})
    with pytest.raises(ValueError, match='gains must be a MFCGains'):
        tde_error_metrics({'a': mfc}, rec, {'a': qdot}, field_names=FIELDS,
                          retunes={'a': [(1, object())]})
