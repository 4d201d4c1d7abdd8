"""Tests of exo_control.laws: hand-computed steps, identities with the paper's equations,
saturation, adaptation, closed-loop checks on exact plants, the registry and input checks."""

import copy
import math
import struct
import sys
import textwrap
from dataclasses import fields
from importlib.metadata import EntryPoint, entry_points

import numpy as np
import pytest
from numpy.testing import assert_allclose

from exo_control import laws
from exo_control.laws import (
    CONTROLLERS, FIELDS, MFANFTSMC, MFC, NFTSMC, TDE2, MFANFTSMCGains, MFCGains, NFTSMCGains,
    StepRecord, TDE2Gains, controller_names, make_controller, tde_stability_ok)

G = 5.0 / 3.0  # gamma = p/l (errata)


def pw(x, c):
    """x^[c] = |x|**c * sgn(x) (paper notation)."""
    return math.copysign(abs(x) ** c, x) if x != 0.0 else 0.0


def sgn(x):
    return (x > 0) - (x < 0)


# Small round gains for the hand computations (dt = 0.01 to keep numbers readable).
DT = 0.01
SURF = dict(sigma1=2.0, sigma2=3.0, phi=1.8, p=5.0, l=3.0)


def mfc_gains(**kw):
    base = dict(alpha=2.0, Kp=3.0, Ki=4.0, sigma1=1.0, sigma2=1.0, phi=1.8, p=5.0, l=3.0,
                tau_max=100.0)
    base.update(kw)
    return MFCGains(**base)


def nftsmc_gains(**kw):
    base = dict(alpha=2.0, lam=1.0, E=4.0, tau_max=100.0, **SURF)
    base.update(kw)
    return NFTSMCGains(**base)


def mfanftsmc_gains(**kw):
    base = dict(alpha=2.0, lam=1.0, E_hat0=0.5, tau_max=100.0, **SURF)
    base.update(kw)
    return MFANFTSMCGains(**base)


def tde2_gains(**kw):
    base = dict(m_bar=0.5, sigma1=2.0, sigma2=0.5, phi=1.8, gamma=1.5, lam=2.0, E_hat0=1.0,
                tau_max=100.0)
    base.update(kw)
    return TDE2Gains(**base)


def table3_hip_fe(name):
    """Table 3 column 3 (hip E/F) gains for each law, tau_max 120 N m."""
    surf = dict(sigma1=20.0, sigma2=40.0, phi=1.8, p=5.0, l=3.0)
    if name == 'mfc':
        return MFCGains(alpha=1.0, Kp=15.0, Ki=10.0, tau_max=120.0, **surf)
    if name == 'nftsmc':
        return NFTSMCGains(alpha=1.0, lam=1.0, E=5.0, tau_max=120.0, **surf)
    if name == 'mfanftsmc':
        return MFANFTSMCGains(alpha=1.0, lam=1.0, E_hat0=0.0, tau_max=120.0, **surf)
    return TDE2Gains(m_bar=0.5, sigma1=1.0, sigma2=0.1, phi=1.8, gamma=G, lam=10.0,
                     E_hat0=0.0, tau_max=120.0)


def random_inputs(n, seed=0):
    rng = np.random.default_rng(seed)
    return [tuple(float(v) for v in row) for row in
            rng.normal(0.0, [0.3, 1.0, 5.0, 0.3, 1.0], size=(n, 5))]


def run(ctrl, inputs):
    return [ctrl.step(*row) for row in inputs]


# --------------------------------------------------------------------------- record

def test_step_record_fields_in_contract_order():
    assert FIELDS == ('q_d', 'qdot_d', 'q', 'qdot', 'e', 'x1', 's', 'E_hat', 'F_hat',
                      'tau_unsat', 'tau')
    assert StepRecord._fields == FIELDS
    rec = MFC(mfc_gains()).step(0.5, 1.0, 0.0, 0.25, 0.5)
    assert isinstance(rec, StepRecord) and len(rec) == 11
    assert (rec.q_d, rec.qdot_d, rec.q, rec.qdot) == (0.5, 1.0, 0.25, 0.5)


# --------------------------------------------------------------------------- hand values

def test_mfc_two_steps_by_hand():
    c = MFC(mfc_gains(), dt=DT)
    r0 = c.step(0.5, 1.0, 99.0, 0.25, 0.5)       # qddot_d is not used by MFC
    # e = 0.25, x1 = 0.01*0.25, F_hat = qdot_0 - alpha*0 = 0.5
    # tau = (1.0 - 0.5 + 3*0.25 + 4*0.0025)/2 = 0.63
    assert_allclose([r0.e, r0.x1, r0.F_hat, r0.tau_unsat, r0.tau, r0.E_hat],
                    [0.25, 0.0025, 0.5, 0.63, 0.63, 0.0], rtol=1e-13, atol=1e-15)
    assert_allclose(r0.s, 0.0025 + 0.0025 ** 1.8 + 0.25 ** G, rtol=1e-13)
    r1 = c.step(0.6, 1.5, 0.0, 0.3, 0.75)
    # e = 0.3, x1 = 0.0055, F_hat = 0.5 - 2*0.63 = -0.76
    # tau = (1.5 + 0.76 + 3*0.3 + 4*0.0055)/2 = 1.591
    assert_allclose([r1.e, r1.x1, r1.F_hat, r1.tau_unsat, r1.tau, r1.E_hat],
                    [0.3, 0.0055, -0.76, 1.591, 1.591, 0.0], rtol=1e-13, atol=1e-15)
    assert_allclose(r1.s, 0.0055 + 0.0055 ** 1.8 + 0.3 ** G, rtol=1e-13)


def _first_order_sliding_expected(E0, adaptive):
    """Hand formulas for two steps of NFTSMC/MFANFTSMC with alpha=2, sigma1=2, sigma2=3."""
    ceq = 1.0 / (2.0 * 3.0 * G)
    # k = 0: q_d=0.5, qdot_d=1.0, q=0.25, qdot=0.5
    e0, x10, F0 = 0.25, 0.0025, 0.5
    s0 = x10 + 2.0 * x10 ** 1.8 + 3.0 * e0 ** G                 # > 0
    tau0 = (1.0 - F0) / 2 + ceq * e0 ** (2 - G) * (1 + 2 * 1.8 * x10 ** 0.8) + (E0 + 1.0) / 2
    E1 = E0 + DT * 3.0 * G * e0 ** (G - 1) * s0 if adaptive else E0
    # k = 1: q_d=0.2, qdot_d=-0.5, q=0.4, qdot=0.1 -> e < 0
    e1, x11 = -0.2, 0.0025 - 0.002
    F1 = 0.5 - 2.0 * tau0
    s1 = x11 + 2.0 * x11 ** 1.8 - 3.0 * 0.2 ** G                 # < 0
    tau1 = ((-0.5 - F1) / 2 - ceq * 0.2 ** (2 - G) * (1 + 3.6 * x11 ** 0.8)
            - (E1 + 1.0) / 2)
    E2 = E1 + DT * 3.0 * G * 0.2 ** (G - 1) * abs(s1) if adaptive else E1
    return (e0, x10, F0, s0, tau0, E0), (e1, x11, F1, s1, tau1, E1), E2


@pytest.mark.parametrize('name', ['nftsmc', 'mfanftsmc'])
def test_sliding_laws_two_steps_by_hand(name):
    if name == 'nftsmc':
        c, exp0, exp1, E2 = (NFTSMC(nftsmc_gains(), dt=DT),
                             *_first_order_sliding_expected(4.0, adaptive=False))
    else:
        c, exp0, exp1, E2 = (MFANFTSMC(mfanftsmc_gains(), dt=DT),
                             *_first_order_sliding_expected(0.5, adaptive=True))
    r0 = c.step(0.5, 1.0, 7.0, 0.25, 0.5)
    r1 = c.step(0.2, -0.5, 7.0, 0.4, 0.1)
    assert exp0[3] > 0 > exp1[3]
    for rec, (e, x1, F, s, tau, E) in ((r0, exp0), (r1, exp1)):
        assert_allclose([rec.e, rec.x1, rec.F_hat, rec.s, rec.tau_unsat, rec.tau, rec.E_hat],
                        [e, x1, F, s, tau, tau, E], rtol=1e-12, atol=1e-15)
    if name == 'mfanftsmc':
        assert_allclose(c.E_hat, E2, rtol=1e-13)
        assert r1.E_hat > r0.E_hat


def test_tde2_two_steps_by_hand():
    c = TDE2(tde2_gains(), dt=DT)
    r0 = c.step(0.1, 0.4, 2.0, 0.0, 0.2)
    # e = 0.1, de = 0.2, x1 = 0.001, F_hat = 0 (no previous sample), s > 0
    s0 = 0.1 + 2.0 * 0.1 ** 1.8 + 0.5 * 0.2 ** 1.5
    tau0 = 0.5 * (2.0 - 0.0 + (1 / (0.5 * 1.5)) * 0.2 ** 0.5 * (1 + 2 * 1.8 * 0.1 ** 0.8)
                  + (1.0 + 2.0) * 1)
    E1 = 1.0 + DT * 0.5 * 1.5 * 0.2 ** 0.5 * s0
    assert_allclose([r0.e, r0.x1, r0.F_hat, r0.s, r0.tau_unsat, r0.tau, r0.E_hat],
                    [0.1, 0.001, 0.0, s0, tau0, tau0, 1.0], rtol=1e-13, atol=1e-15)
    r1 = c.step(0.05, -0.3, -1.0, 0.1, 0.3)
    # e = -0.05, de = -0.6, x1 = 0.0005; ddq_0 = (0.3 - 0.2)/0.01 = 10, F_hat = 10 - tau0/0.5
    F1 = 10.0 - tau0 / 0.5
    s1 = -0.05 - 2.0 * 0.05 ** 1.8 - 0.5 * 0.6 ** 1.5
    tau1 = 0.5 * (-1.0 - F1 - (1 / 0.75) * 0.6 ** 0.5 * (1 + 3.6 * 0.05 ** 0.8) - (E1 + 2.0))
    assert_allclose([r1.e, r1.x1, r1.F_hat, r1.s, r1.tau_unsat, r1.tau, r1.E_hat],
                    [-0.05, 0.0005, F1, s1, tau1, tau1, E1], rtol=1e-12, atol=1e-15)
    assert_allclose(c.E_hat, E1 + DT * 0.5 * 1.5 * 0.6 ** 0.5 * abs(s1), rtol=1e-13)


def test_lumped_terms_the_models_needed_by_hand():
    """F of the first-order model (qdot = F + alpha tau) and of TDE2's (ddq = F + tau/M_bar)."""
    for name in ('mfc', 'nftsmc', 'mfanftsmc'):
        c = make_controller(name, table3_hip_fe(name), dt=DT)   # alpha = 1
        assert c.lumped_term(0.2, 0.5, 3.0) == pytest.approx(0.5 - 1.0 * 3.0)
        assert c.lumped_torque_scale() == 1.0
    c = MFC(mfc_gains(), dt=DT)                                  # alpha = 2
    assert_allclose(c.lumped_term(np.array([0.2, 0.0]), np.array([0.5, 1.0]),
                                  np.array([3.0, -1.0])), [0.5 - 6.0, 1.0 + 2.0])
    assert c.lumped_torque_scale() == 0.5
    c = TDE2(tde2_gains(), dt=DT)                                # M_bar = 0.5
    assert c.lumped_term(0.2, 0.5, 3.0) == pytest.approx((0.5 - 0.2) / DT - 3.0 / 0.5)
    assert c.lumped_torque_scale() == 0.5
    # the estimate of the next step is the term this step needed, from measured values: the
    # TDE error of a plant that is exactly the model is zero
    r0 = c.step(0.1, 0.4, 2.0, 0.0, 0.2)
    r1 = c.step(0.1, 0.4, 2.0, 0.0, 0.3)
    assert r1.F_hat == pytest.approx(c.lumped_term(0.2, 0.3, r0.tau))


def test_sgn_of_zero_is_zero():
    # e = 0 and x1 = 0 -> s = 0: no switching term, no adaptation
    c = MFANFTSMC(mfanftsmc_gains(E_hat0=3.0), dt=DT)
    r = c.step(0.2, 0.7, 0.0, 0.2, 0.1)
    assert r.s == 0.0
    assert_allclose(r.tau_unsat, (0.7 - 0.1) / 2.0, rtol=1e-15)
    assert c.E_hat == 3.0
    t = TDE2(tde2_gains(), dt=DT)
    r = t.step(0.2, 0.1, 1.5, 0.2, 0.1)
    assert r.s == 0.0 and r.tau_unsat == 0.5 * 1.5 and t.E_hat == 1.0


# --------------------------------------------------------------------------- saturation

@pytest.mark.parametrize('sign', [1.0, -1.0])
@pytest.mark.parametrize('name', ['mfc', 'nftsmc', 'mfanftsmc', 'tde2'])
def test_saturation_clips_tau_keeps_unsat_and_tde_uses_applied(name, sign):
    gains = {'mfc': mfc_gains, 'nftsmc': nftsmc_gains, 'mfanftsmc': mfanftsmc_gains,
             'tde2': tde2_gains}[name](tau_max=0.1)
    c = make_controller(name, gains, dt=DT)
    r0 = c.step(sign * 0.5, sign * 1.0, sign * 2.0, 0.0, 0.2)
    assert sign * r0.tau_unsat > 0.1
    assert r0.tau == sign * 0.1
    r1 = c.step(0.0, 0.0, 0.0, 0.0, 0.3)
    if name == 'tde2':
        assert_allclose(r1.F_hat, (0.3 - 0.2) / DT - sign * 0.1 / 0.5, rtol=1e-12)
    else:
        assert_allclose(r1.F_hat, 0.2 - 2.0 * sign * 0.1, rtol=1e-12)


def test_infinite_tau_max_means_no_saturation():
    c = MFC(mfc_gains(tau_max=math.inf), dt=DT)
    r = c.step(100.0, 1e4, 0.0, 0.0, 0.0)
    assert r.tau == r.tau_unsat > 1e3


# --------------------------------------------------------------------------- adaptation

@pytest.mark.parametrize('name', ['mfanftsmc', 'tde2'])
def test_E_hat_never_decreases_on_random_inputs(name):
    c = make_controller(name, table3_hip_fe(name))
    recs = run(c, random_inputs(5000, seed=3))
    E = np.array([r.E_hat for r in recs] + [c.E_hat])
    assert E[0] == 0.0
    assert np.all(np.diff(E) >= 0.0)
    assert E[-1] > 0.0


@pytest.mark.parametrize('name', ['mfanftsmc', 'tde2'])
def test_E_hat_bound_option(name):
    gains = table3_hip_fe(name)
    bounded = type(gains)(**{**_asdict(gains), 'E_hat_max': 0.01})
    c = make_controller(name, bounded)
    recs = run(c, random_inputs(3000, seed=4))
    E = np.array([r.E_hat for r in recs])
    assert E.max() == 0.01 and np.all(np.diff(E) >= 0.0)


def _asdict(g):
    return {f.name: getattr(g, f.name) for f in fields(g)}


@pytest.mark.parametrize('name', ['mfanftsmc', 'tde2'])
def test_leakage_option_decays_towards_E_hat0(name):
    gains = table3_hip_fe(name)
    leaky = type(gains)(**{**_asdict(gains), 'E_hat0': 0.2, 'leakage': 5.0})
    c = make_controller(name, leaky)
    run(c, random_inputs(500, seed=5))
    E_start = c.E_hat
    assert E_start > 0.2
    for _ in range(200):
        # e = de = 0: x1 and s may stay nonzero but the rate |e|**(gamma-1)*|s| is 0
        c.step(0.1, 0.0, 0.0, 0.1, 0.0)
    assert_allclose(c.E_hat, 0.2 + (E_start - 0.2) * math.exp(-5.0 * 1e-3 * 200), rtol=1e-9)


@pytest.mark.parametrize('name', ['mfanftsmc', 'tde2'])
def test_dead_zone_option_freezes_adaptation_for_small_s(name):
    gains = table3_hip_fe(name)
    dz = type(gains)(**{**_asdict(gains), 'dead_zone': 1e3})
    c = make_controller(name, dz)
    recs = run(c, random_inputs(200, seed=6))
    assert all(abs(r.s) <= 1e3 for r in recs)
    assert c.E_hat == 0.0
    c0 = make_controller(name, gains)
    run(c0, random_inputs(200, seed=6))
    assert c0.E_hat > 0.0


# --------------------------------------------------------------------------- identities

def test_nftsmc_with_E_equal_to_E_hat_reproduces_mfanftsmc_step():
    """Same history state (x1, qdot_{k-1}, tau_{k-1}): equal records at step k."""
    ga = table3_hip_fe('mfanftsmc')
    inputs = random_inputs(30, seed=7)
    a = MFANFTSMC(ga)
    for row in inputs:
        a.step(*row)
    # step K-1: a huge error saturates both laws at +tau_max, whatever their gain
    q, qdot = 0.1, 0.2
    sat = (q + 3.0, 1000.0, 0.0, q, qdot)
    ra_sat = a.step(*sat)
    assert ra_sat.tau == 120.0
    # step K: a moderate command that does not saturate
    step_k = (0.12, qdot - 120.0 + 0.05, 0.0, 0.11, 0.25)
    ra = a.step(*step_k)
    assert abs(ra.tau_unsat) < 120.0 and ra.E_hat > 0.0
    n = NFTSMC(NFTSMCGains(alpha=1.0, sigma1=20.0, sigma2=40.0, phi=1.8, p=5.0, l=3.0,
                           lam=1.0, E=ra.E_hat, tau_max=120.0))
    for row in inputs:
        n.step(*row)
    assert n.step(*sat).tau == 120.0
    rn = n.step(*step_k)
    assert rn == ra


def test_nftsmc_equals_mfanftsmc_with_frozen_gain():
    a = MFANFTSMC(mfanftsmc_gains(E_hat0=2.5, E_hat_max=2.5), dt=DT)
    n = NFTSMC(nftsmc_gains(E=2.5), dt=DT)
    inputs = random_inputs(1000, seed=8)
    assert run(a, inputs) == run(n, inputs)


@pytest.mark.parametrize('kp_ki', [(20.0, 1.0), (0.0, 0.0), (123.4, 56.7)])
def test_mfanftsmc_is_tau_iPI_minus_sliding_compensator(kp_ki):
    """Eqs. (9), (16)-(18) with any Kp, Ki equal the simplified law (eq. 20, errata)."""
    Kp, Ki = kp_ki
    alpha, s1, s2, phi, T = 2.0, 2.0, 3.0, 1.8, 1e-3
    c = MFANFTSMC(mfanftsmc_gains(), dt=T)
    recs = run(c, random_inputs(2000, seed=9))
    E_prev = 0.5
    for k, r in enumerate(recs):
        x1, x2 = r.x1, r.e
        tau_ipi = (r.qdot_d - r.F_hat + Kp * r.e + Ki * x1) / alpha
        tau_eq = ((Kp * x2 + Ki * x1) / alpha
                  - pw(x2, 2 - G) * (1 + s1 * phi * abs(x1) ** (phi - 1)) / (alpha * s2 * G))
        tau_cor = -(r.E_hat + 1.0) * sgn(r.s) / alpha
        assert_allclose(r.tau_unsat, tau_ipi - (tau_eq + tau_cor), rtol=1e-9, atol=1e-9)
        simplified = ((r.qdot_d - r.F_hat) / alpha
                      + pw(x2, 2 - G) * (1 + s1 * phi * abs(x1) ** (phi - 1)) / (alpha * s2 * G)
                      + (r.E_hat + 1.0) * sgn(r.s) / alpha)
        assert_allclose(r.tau_unsat, simplified, rtol=1e-12, atol=1e-12)
        assert_allclose(r.s, x1 + s1 * pw(x1, phi) + s2 * pw(x2, G), rtol=1e-12, atol=1e-15)
        assert_allclose(r.E_hat, E_prev, rtol=1e-12)
        E_prev = r.E_hat + T * s2 * G * abs(x2) ** (G - 1) * abs(r.s)
        if k:
            p = recs[k - 1]
            assert_allclose(r.x1, p.x1 + T * r.e, rtol=1e-12, atol=1e-15)
            assert_allclose(r.F_hat, p.qdot - alpha * p.tau, rtol=1e-12, atol=1e-12)
        assert r.tau == max(-100.0, min(100.0, r.tau_unsat))
    assert_allclose(c.E_hat, E_prev, rtol=1e-12)


def test_mfc_reproduces_eq5_with_tde():
    alpha, Kp, Ki, T = 2.0, 3.0, 4.0, 1e-3
    c = MFC(mfc_gains(tau_max=5.0), dt=T)
    recs = run(c, random_inputs(2000, seed=10))
    x1 = 0.0
    for k, r in enumerate(recs):
        x1 += T * (r.q_d - r.q)
        F_hat = (recs[k - 1].qdot - alpha * recs[k - 1].tau) if k else r.qdot
        assert_allclose([r.x1, r.F_hat], [x1, F_hat], rtol=1e-10, atol=1e-12)
        assert_allclose(r.tau_unsat, (r.qdot_d - F_hat + Kp * r.e + Ki * x1) / alpha,
                        rtol=1e-12, atol=1e-12)
        assert r.E_hat == 0.0
    assert any(abs(r.tau_unsat) > 5.0 for r in recs)


def test_tde2_record_identities_on_random_inputs():
    m, s1, s2, phi, gam, lam, T = 0.5, 2.0, 0.5, 1.8, 1.5, 2.0, 1e-3
    c = TDE2(tde2_gains(), dt=T)
    recs = run(c, random_inputs(2000, seed=11))
    qddot_d = [row[2] for row in random_inputs(2000, seed=11)]
    E_prev = 1.0
    for k, r in enumerate(recs):
        e, de = r.q_d - r.q, r.qdot_d - r.qdot
        F_hat = ((r.qdot - recs[k - 1].qdot) / T - recs[k - 1].tau / m) if k else 0.0
        s = e + s1 * pw(e, phi) + s2 * pw(de, gam)
        tau = m * (qddot_d[k] - F_hat
                   + pw(de, 2 - gam) * (1 + s1 * phi * abs(e) ** (phi - 1)) / (s2 * gam)
                   + (E_prev + lam) * sgn(s))
        assert_allclose([r.F_hat, r.s, r.E_hat], [F_hat, s, E_prev], rtol=1e-10, atol=1e-10)
        assert_allclose(r.tau_unsat, tau, rtol=1e-10, atol=1e-9)
        E_prev += T * s2 * gam * abs(de) ** (gam - 1) * abs(s)


# --------------------------------------------------------------------------- exact plants

@pytest.mark.parametrize('name', ['mfc', 'nftsmc', 'mfanftsmc'])
def test_tde_on_exact_first_order_plant_tracks_ramp(name):
    """Plant qdot = F + alpha*tau (algebraic, constant F): F_hat is exact, the ramp is tracked.

    The first-order laws' torque does not depend on the current qdot argument after k = 0,
    so a copy of the controller gives tau_k, and the plant reports qdot_k = F + alpha*tau_k.
    """
    F, alpha, T = 2.0, 2.0, 1e-3
    surf = dict(sigma1=10.0, sigma2=15.0, phi=1.8, p=5.0, l=3.0, alpha=alpha, tau_max=100.0)
    gains = {'mfc': MFCGains(Kp=20.0, Ki=50.0, **surf),
             'nftsmc': NFTSMCGains(lam=1.0, E=5.0, **surf),
             'mfanftsmc': MFANFTSMCGains(lam=1.0, E_hat0=0.0, **surf)}[name]
    c = make_controller(name, gains, dt=T)
    q, recs = 0.3, []
    for k in range(3000):
        q_d, qdot_d = 0.5 * k * T, 0.5
        if k == 0:
            qdot = F                    # at rest: tau_{-1} = 0
        else:
            tau = copy.copy(c).step(q_d, qdot_d, 0.0, q, 0.0).tau
            qdot = F + alpha * tau
        r = c.step(q_d, qdot_d, 0.0, q, qdot)
        if k:
            assert r.tau == tau
        recs.append(r)
        q += T * (F + alpha * r.tau)
    assert recs[0].F_hat == F
    assert_allclose([r.F_hat for r in recs[2:]], F, rtol=0, atol=1e-12)
    err = max(abs(r.e) for r in recs[-1000:])
    assert abs(recs[0].e) == pytest.approx(0.3)
    assert err < (1e-3 if name == 'mfc' else 0.01)
    assert max(abs(r.tau) for r in recs[-1000:]) < 100.0


def _inertia_plant_run(m_bar, J=0.5, h=-3.0, n=3000, T=1e-3):
    """TDE2 on J*ddq = tau + h, exact zero-order-hold integration; ramp reference."""
    c = TDE2(TDE2Gains(m_bar=m_bar, sigma1=1.0, sigma2=0.1, phi=1.8, gamma=G, lam=10.0,
                       E_hat0=0.0, tau_max=math.inf), dt=T)
    q, qdot, recs = 0.05, 0.0, []
    for k in range(n):
        r = c.step(0.5 * k * T, 0.5, 0.0, q, qdot)
        recs.append(r)
        if not abs(r.tau) < 1e6:
            break
        acc = (r.tau + h) / J
        q += T * qdot + 0.5 * T * T * acc
        qdot += T * acc
    return recs


def test_tde2_exact_second_order_plant_estimates_and_tracks():
    J, h = 0.5, -3.0
    recs = _inertia_plant_run(m_bar=J, J=J, h=h)
    assert len(recs) == 3000
    # with M_bar = J the estimate is the true F = h/J from the second step on
    assert_allclose([r.F_hat for r in recs[1:]], h / J, rtol=0, atol=1e-8)
    assert max(abs(r.e) for r in recs[-1000:]) < 1e-3


def test_tde2_stability_bound_matches_tde_stability_ok():
    J = 0.5
    stable = _inertia_plant_run(m_bar=1.6 * J, J=J)
    assert tde_stability_ok(1.6 * J, J)
    assert len(stable) == 3000 and max(abs(r.e) for r in stable[-1000:]) < 1e-2
    unstable = _inertia_plant_run(m_bar=2.4 * J, J=J)
    assert not tde_stability_ok(2.4 * J, J)
    assert len(unstable) < 3000


def test_tde_stability_ok_arguments():
    assert tde_stability_ok(0.5, 0.3) and not tde_stability_ok(0.6, 0.3)
    for bad in (0.0, -1.0, math.nan, math.inf, 'x', True):
        with pytest.raises(ValueError, match='m_bar'):
            tde_stability_ok(bad, 1.0)
        with pytest.raises(ValueError, match='inertia'):
            tde_stability_ok(1.0, bad)


# --------------------------------------------------------------------------- api

@pytest.mark.parametrize('name', ['mfc', 'nftsmc', 'mfanftsmc', 'tde2'])
def test_reset_restarts_at_step_zero(name):
    c = make_controller(name, table3_hip_fe(name))
    inputs = random_inputs(200, seed=12)
    first = run(c, inputs)
    c.reset()
    assert run(c, inputs) == first
    fresh = make_controller(name, table3_hip_fe(name))
    assert run(fresh, inputs[:5]) == first[:5]


@pytest.mark.parametrize('name, arg', [(n, a) for n in ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')
                                       for a in range(5) if n == 'tde2' or a != 2])
def test_non_finite_input_rejected_and_state_kept(name, arg):
    # (qddot_d, argument 2, is used only by tde2)
    c = make_controller(name, table3_hip_fe(name))
    ref = make_controller(name, table3_hip_fe(name))
    inputs = random_inputs(3, seed=13)
    c.step(*inputs[0])
    ref.step(*inputs[0])
    bad = list(inputs[1])
    bad[arg] = math.nan
    argname = ('q_d', 'qdot_d', 'qddot_d', 'q', 'qdot')[arg]
    with pytest.raises(ValueError, match=rf'\b{argname}\b'):
        c.step(*bad)
    assert c.step(*inputs[1]) == ref.step(*inputs[1])


def test_first_order_laws_ignore_qddot_d():
    for name in ('mfc', 'nftsmc', 'mfanftsmc'):
        a = make_controller(name, table3_hip_fe(name))
        b = make_controller(name, table3_hip_fe(name))
        for row in random_inputs(50, seed=14):
            assert a.step(*row) == b.step(row[0], row[1], 0.0, row[3], row[4])


@pytest.mark.parametrize('name', ['mfc', 'nftsmc', 'mfanftsmc', 'tde2'])
def test_uses_qddot_d_declares_what_step_does(name):
    """A law that declares ``uses_qddot_d = False`` gives the same steps for any qddot_d (what
    replay relies on); tde2 declares True and does read it."""
    law = CONTROLLERS[name]
    a = make_controller(name, table3_hip_fe(name))
    b = make_controller(name, table3_hip_fe(name))
    same = all(a.step(*row) == b.step(row[0], row[1], 0.0, row[3], row[4])
               for row in random_inputs(50, seed=15))
    assert law.uses_qddot_d is (not same)
    assert law.uses_qddot_d is (name == 'tde2')


def test_declaration_defaults_of_a_law_that_declares_nothing():
    """A law without declarations is treated safely: it may read qddot_d, needs no J, has no
    start-up checks; its gain keys come from its gains_type."""
    from dataclasses import dataclass, field

    @dataclass(frozen=True)
    class G:
        tau_max: float
        lam: float = field(default=0.0, metadata={'yaml': 'lambda'})

    class Plain(laws.JointController):
        name = 'plain'
        gains_type = G

        def reset(self):
            pass

        def step(self, q_d, qdot_d, qddot_d, q, qdot):  # pragma: no cover
            raise NotImplementedError

    assert Plain.uses_qddot_d is True and Plain.needs_joint_inertia is False
    assert Plain.gain_keys() == ('tau_max', 'lambda')
    assert dict(Plain.gain_parameters()) == {'gain_tau_max': 'tau_max', 'gain_lambda': 'lambda'}
    assert Plain.startup_checks(G(1.0)) == ()

    @dataclass(frozen=True)
    class Clash:
        E: float
        e: float

    class Clashing(Plain):
        gains_type = Clash

    with pytest.raises(ValueError, match="gain keys 'E' and 'e' share the parameter name gain_e"):
        Clashing.gain_parameters()


def test_controller_arguments_are_checked():
    with pytest.raises(TypeError):
        MFC(mfc_gains(), 1e-3)                      # dt is keyword-only
    for bad in (0.0, -1e-3, math.nan, math.inf, '1e-3', True, None):
        with pytest.raises(ValueError, match='dt'):
            MFC(mfc_gains(), dt=bad)
    with pytest.raises(ValueError, match='gains must be a MFCGains'):
        MFC(nftsmc_gains())
    with pytest.raises(ValueError, match='gains'):
        make_controller('tde2', mfanftsmc_gains())
    c = TDE2(tde2_gains(), dt=2e-3)
    assert c.dt == 2e-3 and c.gains == tde2_gains() and c.name == 'tde2'


@pytest.mark.parametrize('factory, field, value, match', [
    (mfc_gains, 'alpha', 0.0, 'alpha must be > 0'),
    (mfc_gains, 'Kp', -1.0, 'Kp must be >= 0'),
    (mfc_gains, 'Ki', math.nan, 'Ki must be finite'),
    (mfc_gains, 'tau_max', 0.0, 'tau_max must be > 0'),
    (mfc_gains, 'p', 3.0, 'p/l must satisfy 1 < p/l < 2'),      # l/p as printed: 0.6
    (mfc_gains, 'l', 2.0, 'p/l must satisfy'),                   # 2.5
    (mfc_gains, 'phi', 1.6, 'phi must be > p/l'),
    (mfc_gains, 'sigma2', -3.0, 'sigma2 must be > 0'),
    (nftsmc_gains, 'E', -1.0, 'E must be >= 0'),
    (nftsmc_gains, 'lam', -1.0, 'lambda must be >= 0'),
    (nftsmc_gains, 'sigma1', 'ten', 'sigma1 must be a real number'),
    (mfanftsmc_gains, 'E_hat0', -0.1, 'E_hat0 must be >= 0'),
    (mfanftsmc_gains, 'E_hat_max', 0.1, 'E_hat_max must be >= E_hat0'),
    (mfanftsmc_gains, 'leakage', -1.0, 'leakage must be >= 0'),
    (mfanftsmc_gains, 'dead_zone', math.inf, 'dead_zone must be finite'),
    (mfanftsmc_gains, 'alpha', True, 'alpha must be a real number'),
    (tde2_gains, 'm_bar', 0.0, 'm_bar must be > 0'),
    (tde2_gains, 'gamma', 2.0, 'gamma must satisfy 1 < gamma < 2'),
    (tde2_gains, 'phi', 1.2, 'phi must be > gamma'),
])
def test_gains_are_validated(factory, field, value, match):
    with pytest.raises(ValueError, match=match):
        factory(**{field: value})


def test_gains_are_frozen_floats():
    g = mfanftsmc_gains(alpha=2)
    assert type(g.alpha) is float and g.gamma == 5.0 / 3.0
    with pytest.raises(AttributeError):
        g.alpha = 3.0


# --------------------------------------------------------------------------- registry

def test_builtin_laws_are_registered_as_entry_points():
    eps = {ep.name: ep for ep in entry_points(group=laws.ENTRY_POINT_GROUP)}
    for name, cls in (('mfc', MFC), ('nftsmc', NFTSMC), ('mfanftsmc', MFANFTSMC), ('tde2', TDE2)):
        assert eps[name].value == f'exo_control.laws:{cls.__name__}'
        assert eps[name].load() is cls
        assert CONTROLLERS[name] is cls and cls.name == name
    assert controller_names()[:4] == ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')
    assert set(controller_names()) == set(CONTROLLERS)
    with pytest.raises(TypeError):
        CONTROLLERS['x'] = MFC


def test_make_controller_unknown_name_lists_known():
    with pytest.raises(ValueError, match=r"unknown controller 'pid' \(known: mfc, nftsmc, "
                                         r"mfanftsmc, tde2"):
        make_controller('pid', mfc_gains())
    with pytest.raises(ValueError, match='unknown controller'):
        make_controller(None, mfc_gains())
    assert isinstance(make_controller('mfanftsmc', mfanftsmc_gains(), dt=2e-3), MFANFTSMC)


def test_third_party_entry_point_is_registered(tmp_path, monkeypatch):
    (tmp_path / 'exo_plugin_mod.py').write_text(textwrap.dedent('''
        from dataclasses import dataclass
        from exo_control.laws import JointController, StepRecord

        @dataclass(frozen=True)
        class ZeroGains:
            tau_max: float

        class Zero(JointController):
            name = 'zero'
            gains_type = ZeroGains
            def reset(self):
                pass
            def step(self, q_d, qdot_d, qddot_d, q, qdot):
                e = q_d - q
                return StepRecord(q_d, qdot_d, q, qdot, e, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

        class NotAController:
            name = 'bogus'
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, 'exo_plugin_mod', raising=False)
    group = laws.ENTRY_POINT_GROUP
    fake = list(entry_points(group=group)) + [
        EntryPoint('zero', 'exo_plugin_mod:Zero', group),
        EntryPoint('bogus', 'exo_plugin_mod:NotAController', group),
        EntryPoint('missing', 'no_such_module_xyz:Law', group),
        EntryPoint('renamed', 'exo_plugin_mod:Zero', group),
        EntryPoint('mfc', 'exo_plugin_mod:Zero', group),
    ]
    monkeypatch.setattr(laws, 'entry_points', lambda group: [ep for ep in fake
                                                             if ep.group == group])
    with pytest.warns(RuntimeWarning) as caught:
        registry = laws._build_registry()
    messages = ' '.join(str(w.message) for w in caught)
    for name in ('bogus', 'missing', 'renamed', 'mfc'):
        assert name in messages
    assert registry['zero'].__name__ == 'Zero'
    assert registry['mfc'] is MFC
    assert set(registry) == {'mfc', 'nftsmc', 'mfanftsmc', 'tde2', 'zero'}
    ctrl = registry['zero'](registry['zero'].gains_type(tau_max=1.0))
    assert ctrl.step(1.0, 0.0, 0.0, 0.25, 0.0).e == 0.75


# --------------------------------------------------------------------------- retune

_F11 = struct.Struct('<11d')
_SMALL_GAINS = {'mfc': mfc_gains, 'nftsmc': nftsmc_gains, 'mfanftsmc': mfanftsmc_gains,
                'tde2': tde2_gains}


def _bits(recs):
    """The float64 bit patterns of step records (0.0 and -0.0 differ)."""
    return [_F11.pack(*r) for r in recs]


def _state(c):
    """The law's state (what a retune keeps), by its slot names."""
    return {n: getattr(c, n) for n in ('_x1', '_qdot_prev', '_tau_prev', '_E_hat')
            if hasattr(c, n)}


@pytest.mark.parametrize('name', ['mfc', 'nftsmc', 'mfanftsmc', 'tde2'])
def test_retune_to_equal_gains_changes_nothing_bit_for_bit(name):
    gains = table3_hip_fe(name)
    if name in ('mfanftsmc', 'tde2'):  # the options on: bound, leak and dead zone in play
        gains = type(gains)(**{**_asdict(gains), 'E_hat_max': 0.05, 'leakage': 2.0,
                               'dead_zone': 1e-4})
    inputs = random_inputs(2000, seed=21)
    plain = make_controller(name, gains)
    expected = run(plain, inputs)
    retuned = make_controller(name, gains)
    got = []
    for k, row in enumerate(inputs):
        if k % 7 == 3:
            retuned.retune(type(gains)(**_asdict(gains)))  # equal, another object
        got.append(retuned.step(*row))
    assert _bits(got) == _bits(expected)
    assert _state(retuned) == _state(plain)


@pytest.mark.parametrize('name', ['mfc', 'nftsmc', 'mfanftsmc', 'tde2'])
def test_retune_mid_run_equals_the_new_law_continued_from_the_same_state(name):
    """Reference: a law built with the new gains whose state is set by hand to the old law's
    state at the switch (x1, qdot_{k-1}, tau_{k-1}, E_hat); the steps after it agree bit for
    bit, and the steps before it are the old law's."""
    old = _SMALL_GAINS[name]()
    new = _SMALL_GAINS[name](**({'alpha': 1.5} if name != 'tde2' else {'m_bar': 0.8}),
                             sigma1=1.2, tau_max=50.0,
                             **({'Kp': 5.0, 'Ki': 0.5} if name == 'mfc' else {}),
                             **({'E': 6.0} if name == 'nftsmc' else {}))
    inputs = random_inputs(600, seed=22)
    c = make_controller(name, old, dt=DT)
    before = run(c, inputs[:300])
    assert _bits(before) == _bits(run(make_controller(name, old, dt=DT), inputs[:300]))
    state = _state(c)
    c.retune(new)
    assert c.gains is new and c.dt == DT
    ref = make_controller(name, new, dt=DT)
    for slot, value in state.items():
        setattr(ref, slot, value)
    if name == 'nftsmc':  # its E_hat is the constant E: the new one
        ref._E_hat = 6.0
    assert _bits(run(c, inputs[300:])) == _bits(run(ref, inputs[300:]))


def test_mfc_step_after_a_retune_by_hand():
    """The first step after a retune: the new alpha, Kp, Ki on the kept x1, qdot_{k-1},
    tau_{k-1} (eq. 5 with the TDE of eq. 7), in the law's order of operations."""
    c = MFC(mfc_gains(), dt=DT)
    prev = run(c, random_inputs(40, seed=23))[-1]
    c.retune(mfc_gains(alpha=1.5, Kp=5.0, Ki=0.5))
    q_d, qdot_d, q, qdot = 0.3, -0.4, 0.1, 0.2
    rec = c.step(q_d, qdot_d, 0.0, q, qdot)
    e = q_d - q
    x1 = prev.x1 + DT * e
    F_hat = prev.qdot - 1.5 * prev.tau
    tau_unsat = (qdot_d - F_hat + 5.0 * e + 0.5 * x1) / 1.5
    assert (rec.e, rec.x1, rec.F_hat, rec.tau_unsat) == (e, x1, F_hat, tau_unsat)
    assert rec.tau == max(-100.0, min(100.0, tau_unsat))


def test_tde2_estimate_after_a_retune_uses_the_new_m_bar():
    c = TDE2(tde2_gains(), dt=DT)
    prev = run(c, random_inputs(40, seed=24))[-1]
    c.retune(tde2_gains(m_bar=0.8))
    rec = c.step(0.3, -0.4, 1.0, 0.1, 0.2)
    assert rec.F_hat == (0.2 - prev.qdot) * (1.0 / DT) - prev.tau * (1.0 / 0.8)


def test_nftsmc_retune_of_E_moves_the_switching_term_only():
    """Steps 0, 1 of the hand computation with E 4 -> 6 between them: E_hat of step 1 is the new
    E and tau_1 moves by -(6 - 4)/alpha (s_1 < 0); e, x1, s, F_hat do not move."""
    (_, _, _, _, tau0, _), (e1, x11, F1, s1, tau1, _), _ = _first_order_sliding_expected(
        4.0, adaptive=False)
    c = NFTSMC(nftsmc_gains(), dt=DT)
    assert_allclose(c.step(0.5, 1.0, 0.0, 0.25, 0.5).tau, tau0, rtol=1e-13)
    c.retune(nftsmc_gains(E=6.0))
    r1 = c.step(0.2, -0.5, 0.0, 0.4, 0.1)
    assert r1.E_hat == 6.0
    assert_allclose([r1.e, r1.x1, r1.F_hat, r1.s], [e1, x11, F1, s1], rtol=1e-13)
    assert_allclose(r1.tau, tau1 - 2.0 / 2.0, rtol=1e-13)


@pytest.mark.parametrize('name', ['mfanftsmc', 'tde2'])
def test_retune_clamps_the_adaptive_estimate_into_the_new_range(name):
    gains = table3_hip_fe(name)
    c = make_controller(name, gains)
    run(c, random_inputs(3000, seed=25))
    grown = c.E_hat
    assert grown > 0.01
    c.retune(type(gains)(**{**_asdict(gains), 'E_hat_max': 0.01}))      # a lower bound
    assert c.E_hat == 0.01
    assert c.step(*random_inputs(1, seed=26)[0]).E_hat == 0.01
    c.retune(gains)                                                      # no bound: kept
    assert c.E_hat == 0.01
    c.retune(type(gains)(**{**_asdict(gains), 'E_hat0': 0.5}))          # above: lifted
    assert c.E_hat == 0.5
    assert c.step(*random_inputs(1, seed=27)[0]).E_hat == 0.5


def test_retune_refuses_another_laws_gains_and_keeps_everything():
    c = MFANFTSMC(mfanftsmc_gains(), dt=DT)
    ref = MFANFTSMC(mfanftsmc_gains(), dt=DT)
    inputs = random_inputs(60, seed=28)
    run(c, inputs[:30])
    run(ref, inputs[:30])
    with pytest.raises(ValueError, match='gains must be a MFANFTSMCGains'):
        c.retune(nftsmc_gains())
    assert c.gains == mfanftsmc_gains()
    assert _bits(run(c, inputs[30:])) == _bits(run(ref, inputs[30:]))
