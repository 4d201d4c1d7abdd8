"""Forward kinematics (hand-computed cases, sign conventions) and the closed-form IK."""

import math

import numpy as np
import pytest

from exo_description.kinematics import (ankle_position, ankle_positions, dh_transform,
                                        forward_kinematics, inverse_kinematics,
                                        inverse_kinematics_batch, joint_to_theta, LegIK,
                                        sagittal_constraint, theta_to_joint)

THIGH, SHANK, HIP_DROP = 0.465, 0.37, 0.139
N_RANDOM = 1000


def test_dh_transform_matches_craig_product():
    def rot_x(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def rot_z(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def trans(x, y, z):
        m = np.eye(4)
        m[:3, 3] = (x, y, z)
        return m

    alpha, a, theta, d = -0.7, 0.2, 1.1, -0.3
    expected = rot_x(alpha) @ trans(a, 0, 0) @ rot_z(theta) @ trans(0, 0, d)
    np.testing.assert_allclose(dh_transform(alpha, a, theta, d), expected, atol=1e-15)


def test_neutral_stance_hand_computed(dh):
    for leg, x in ((dh.left, 0.175), (dh.right, -0.175)):
        frames = forward_kinematics(leg, np.zeros(5))
        origins = [f[:3, 3] for f in frames]
        np.testing.assert_allclose(origins[0], [x - math.copysign(0.045, x), 0, 0], atol=1e-15)
        np.testing.assert_allclose(origins[1], [x, -HIP_DROP, 0], atol=1e-15)
        np.testing.assert_allclose(origins[2], [x, -HIP_DROP, 0], atol=1e-15)
        np.testing.assert_allclose(origins[3], [x, -HIP_DROP - THIGH, 0], atol=1e-15)
        np.testing.assert_allclose(origins[4], [x, -0.974, 0], atol=1e-15)
        np.testing.assert_allclose(ankle_position(leg, np.zeros(5)), [x, -0.974, 0], atol=1e-15)
        # axes at neutral: z1 forward, z2 up, z3 = z4 = z5 left; thigh/shank (x3, x4) down,
        # foot (x5) forward, so the sole is parallel to the ground.
        np.testing.assert_allclose(frames[0][:3, 2], [0, 0, 1], atol=1e-15)
        np.testing.assert_allclose(frames[1][:3, 2], [0, 1, 0], atol=1e-15)
        for k in (2, 3, 4):
            np.testing.assert_allclose(frames[k][:3, 2], [1, 0, 0], atol=1e-15)
        np.testing.assert_allclose(frames[2][:3, 0], [0, -1, 0], atol=1e-15)
        np.testing.assert_allclose(frames[3][:3, 0], [0, -1, 0], atol=1e-15)
        np.testing.assert_allclose(frames[4][:3, 0], [0, 0, 1], atol=1e-15)
        assert sagittal_constraint(leg, np.zeros(5)) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize('knee', [math.pi / 2, 0.6])
def test_pure_knee_flexion_hand_computed(dh, knee):
    # Thigh straight down to the knee at y = -0.604; the shank swings backwards (-z0) by `knee`.
    frames = forward_kinematics(dh.left, [0, 0, 0, knee, 0])
    np.testing.assert_allclose(frames[3][:3, 3], [0.175, -0.604, 0], atol=1e-15)
    expected = [0.175, -0.604 - SHANK * math.cos(knee), -SHANK * math.sin(knee)]
    np.testing.assert_allclose(frames[4][:3, 3], expected, atol=1e-15)
    # without ankle motion the foot turns toes-down with the shank
    np.testing.assert_allclose(frames[4][:3, 0], [0, -math.sin(knee), math.cos(knee)], atol=1e-15)


def test_hip_flexion_and_abduction_hand_computed(dh):
    p = ankle_position(dh.left, [0, 0, math.pi / 2, 0, 0])
    np.testing.assert_allclose(p, [0.175, -HIP_DROP, THIGH + SHANK], atol=1e-15)
    a = 0.3
    p = ankle_position(dh.left, [a, 0, 0, 0, 0])   # rotation about z0 through (0.13, 0, 0)
    np.testing.assert_allclose(p, [0.13 + 0.045 * math.cos(a) + 0.974 * math.sin(a),
                                   0.045 * math.sin(a) - 0.974 * math.cos(a), 0], atol=1e-15)
    p = ankle_position(dh.right, [a, 0, 0, 0, 0])
    np.testing.assert_allclose(p, [-0.13 - 0.045 * math.cos(a) - 0.974 * math.sin(a),
                                   0.045 * math.sin(a) - 0.974 * math.cos(a), 0], atol=1e-15)


@pytest.mark.parametrize('side', ['left', 'right'])
def test_anatomical_sign_conventions(dh, side):
    leg = dh.leg(side)
    lateral = 1.0 if side == 'left' else -1.0
    p0 = ankle_position(leg, np.zeros(5))
    d = 0.2
    # hip flexion: ankle forward (+z0) and up
    dp = ankle_position(leg, [0, 0, d, 0, 0]) - p0
    assert dp[2] > 0.15 and dp[1] > 0
    # knee flexion: ankle backward (-z0) and up
    dp = ankle_position(leg, [0, 0, 0, d, 0]) - p0
    assert dp[2] < -0.05 and dp[1] > 0
    # abduction: ankle moves laterally (left +x0, right -x0)
    dp = ankle_position(leg, [d, 0, 0, 0, 0]) - p0
    assert lateral * dp[0] > 0.15
    # external rotation (knee flexed so the ankle leaves the rotation axis): toes turn outwards
    toes = forward_kinematics(leg, [0, d, 0, 0.5, 0.5])[4][:3, 0]
    assert lateral * toes[0] > 0.1
    # dorsiflexion: toes up (+y0)
    toes = forward_kinematics(leg, [0, 0, 0, 0, d])[4][:3, 0]
    assert toes[1] == pytest.approx(math.sin(d), abs=1e-15)
    # sole parallel to the ground <=> ankle_fe = knee_fe - hip_fe
    q = [0.05, 0.0, 0.4, 0.7, 0.3]
    assert sagittal_constraint(leg, q) == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(forward_kinematics(leg, q)[4][:3, 0][1], 0.0, atol=1e-15)


def test_theta_mapping_roundtrip(dh):
    q = np.array([0.1, -0.2, 0.3, 0.4, -0.5])
    for leg in dh.legs:
        np.testing.assert_allclose(theta_to_joint(leg, joint_to_theta(leg, q)), q, atol=1e-15)


def _random_walking_configs(rng, n, q_hip_ei=0.0):
    q = np.column_stack([
        rng.uniform(-0.2, 0.3, n),           # hip A/A
        np.full(n, q_hip_ei),                # hip E/I held
        rng.uniform(-0.2, 0.9, n),           # hip F/E
        rng.uniform(0.05, 1.3, n),           # knee F/E, flexed
        np.zeros(n),
    ])
    q[:, 4] = q[:, 3] - q[:, 2]              # sole parallel to the ground
    return q


@pytest.mark.parametrize('side', ['left', 'right'])
def test_ik_roundtrip_random_targets(dh, side):
    leg = dh.leg(side)
    rng = np.random.default_rng(20240 + (side == 'right'))
    q_true = _random_walking_configs(rng, N_RANDOM)
    targets = np.array([ankle_position(leg, q) for q in q_true])
    q_ik = np.array([inverse_kinematics(leg, p) for p in targets])
    reached = np.array([ankle_position(leg, q) for q in q_ik])
    np.testing.assert_allclose(reached, targets, rtol=0, atol=1e-9)
    np.testing.assert_allclose(q_ik, q_true, rtol=0, atol=1e-9)
    for q in q_ik[:50]:
        assert sagittal_constraint(leg, q) == pytest.approx(0.0, abs=1e-12)
    # vectorised versions agree with the scalar ones
    np.testing.assert_allclose(ankle_positions(leg, q_true), targets, rtol=0, atol=1e-14)
    np.testing.assert_allclose(inverse_kinematics_batch(leg, targets), q_ik, rtol=0, atol=1e-12)


@pytest.mark.parametrize('side', ['left', 'right'])
def test_ik_with_held_hip_rotation(dh, side):
    leg = dh.leg(side)
    rng = np.random.default_rng(7)
    for q_ei in (-0.05, 0.1):
        q_true = _random_walking_configs(rng, 200, q_hip_ei=q_ei)
        targets = ankle_positions(leg, q_true)
        q_ik = inverse_kinematics_batch(leg, targets, q_hip_ei=q_ei)
        np.testing.assert_allclose(q_ik, q_true, rtol=0, atol=1e-9)
        q_one = inverse_kinematics(leg, targets[0], q_hip_ei=q_ei)
        np.testing.assert_allclose(ankle_position(leg, q_one), targets[0], rtol=0, atol=1e-9)


def test_ik_knee_branches(dh):
    leg = dh.left
    q = np.array([0.02, 0.0, 0.3, 0.8, 0.5])
    p = ankle_position(leg, q)
    q_ext = inverse_kinematics(leg, p, knee='extended')
    assert q_ext[3] == pytest.approx(-0.8, abs=1e-9)
    np.testing.assert_allclose(ankle_position(leg, q_ext), p, atol=1e-9)
    np.testing.assert_allclose(inverse_kinematics_batch(leg, p[None], knee='extended')[0], q_ext,
                               atol=1e-12)
    with pytest.raises(ValueError, match='knee'):
        inverse_kinematics(leg, p, knee='bent')


def test_ik_neutral_stance(dh):
    for leg in dh.legs:
        q = inverse_kinematics(leg, ankle_position(leg, np.zeros(5)))
        # full extension: acos is ill-conditioned at 1, so the knee comes back within ~1e-7 rad
        np.testing.assert_allclose(q, np.zeros(5), atol=1e-6)


@pytest.mark.parametrize('target, message', [
    ([0.175, -1.2, 0.0], 'out of reach'),          # beyond thigh + shank
    ([0.175, -0.2, 0.0], 'out of reach'),          # closer than |thigh - shank|
    ([0.13, 0.0, 0.0], 'out of reach'),            # on the hip A/A axis, inside the lateral offset
    ([0.175, -0.9, 1.5], 'out of reach'),
])
def test_ik_unreachable_target(dh, target, message):
    with pytest.raises(ValueError, match=message):
        inverse_kinematics(dh.left, target)
    with pytest.raises(ValueError, match='row 1'):
        inverse_kinematics_batch(dh.left, [[0.175, -0.9, 0.0], target])


def test_ik_rejects_bad_input(dh):
    with pytest.raises(ValueError, match='p:'):
        inverse_kinematics(dh.left, [0.1, 0.2])
    with pytest.raises(ValueError, match='p:'):
        inverse_kinematics(dh.left, [0.1, float('nan'), 0.0])
    with pytest.raises(ValueError, match='q_hip_ei'):
        inverse_kinematics(dh.left, [0.175, -0.9, 0.0], q_hip_ei=math.pi / 2)
    with pytest.raises(ValueError, match='q:'):
        forward_kinematics(dh.left, [0.0] * 4)


def _ik_by_the_formulas(leg, p, q_hip_ei, knee):
    """The closed form of the module docstring, written out with numpy (the reference)."""
    rows = leg.rows
    a0, a1, d2, big_l, s = rows[0].a, rows[1].a, rows[1].d, rows[3].a, rows[4].a
    th2 = rows[1].theta(q_hip_ei)
    x = -p[2] / math.sin(th2)
    a_ = a1 + math.cos(th2) * x
    dx = p[0] - a0
    b = -math.sqrt(max(dx * dx + p[1] * p[1] - a_ * a_, 0.0))
    th1 = math.atan2(p[1], dx) - math.atan2(b, a_)
    z = b - d2
    c4 = min(1.0, max(-1.0, (x * x + z * z - big_l ** 2 - s ** 2) / (2.0 * big_l * s)))
    cands = [math.acos(c4), -math.acos(c4)]
    qk = [rows[3].anatomical(t) for t in cands]
    th4 = cands[int(np.argmax(qk) if knee == 'flexed' else np.argmin(qk))]
    th3 = math.atan2(-z, x) - math.atan2(s * math.sin(th4), big_l + s * c4)
    q = theta_to_joint(leg, np.array([th1, th2, th3, th4, -th3 - th4]))
    q[1] = q_hip_ei
    return q


@pytest.mark.parametrize('side', ['left', 'right'])
@pytest.mark.parametrize('knee', ['flexed', 'extended'])
def test_leg_ik_is_the_closed_form_bit_for_bit(dh, side, knee):
    leg = dh.leg(side)
    rng = np.random.default_rng(31 + (side == 'right') + 2 * (knee == 'flexed'))
    for q_ei in (0.0, -0.05, 0.1):
        q_true = _random_walking_configs(rng, 300, q_hip_ei=q_ei)
        if knee == 'extended':
            q_true[:, 3] = -q_true[:, 3]
        ik = LegIK(leg, q_hip_ei=q_ei, knee=knee)
        for p in ankle_positions(leg, q_true):
            want = _ik_by_the_formulas(leg, p, q_ei, knee)
            got = ik(*(float(v) for v in p))
            assert type(got) is tuple and all(type(v) is float for v in got)
            assert np.array(got).tobytes() == want.tobytes()
            assert inverse_kinematics(leg, p, q_hip_ei=q_ei, knee=knee).tobytes() == \
                want.tobytes()


def test_leg_ik_errors_are_those_of_inverse_kinematics(dh):
    ik = LegIK(dh.left)
    for target in ([0.175, -1.2, 0.0], [0.13, 0.0, 0.0]):
        with pytest.raises(ValueError) as scalar:
            inverse_kinematics(dh.left, target)
        with pytest.raises(ValueError) as fixed:
            ik(*target)
        assert str(fixed.value) == str(scalar.value)
        assert 'out of reach of the left leg' in str(fixed.value)
    with pytest.raises(ValueError, match=r'p: expected 3 finite coordinates \(m\), got'):
        ik(0.1, float('inf'), 0.0)
    with pytest.raises(ValueError, match='edge-on'):
        LegIK(dh.left, q_hip_ei=math.pi / 2)
    with pytest.raises(ValueError, match='q_hip_ei: expected a finite angle'):
        LegIK(dh.left, q_hip_ei=float('nan'))
    with pytest.raises(ValueError, match='knee'):
        LegIK(dh.left, knee='bent')
