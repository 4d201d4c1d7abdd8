"""
Per-joint control laws: TDE-iPI (MFC), NFTSMC, MFANFTSMC and a second-order TDE law.

Pure Python scalar math (``math`` only, no ROS, no numpy): one controller object per
joint, stepped once per sample (T = 1 ms by default). The first three laws follow
section 4 of the paper as fixed by ``PAPER_NOTES.md`` section 4 (errata applied: the
sliding-surface exponent is gamma = p/l = 5/3, and the extra factor phi of eqs. (15)
and (19) is dropped); ``TDE2`` is a classical second-order time-delay-estimation law
that is not part of the paper.

Notation (per joint)
--------------------
``e = q_d - q`` (= x2), ``x1 = integral of e`` (``x1_k = x1_{k-1} + T*e_k``),
``x^[c] = |x|**c * sgn(x)``, ``sgn(0) = 0``.

First-order ultra-local model (eq. 4) ``dq/dt = F + alpha*tau`` with the one-sample
time-delay estimate (eq. 7) ``F_hat_k = qdot_{k-1} - alpha*tau_{k-1}``, where
``tau_{k-1}`` is the torque actually applied (after saturation); at ``k = 0``,
``qdot_{-1} = qdot_0`` and ``tau_{-1} = 0``.

* MFC (TDE-iPI, eq. 5 with F -> F_hat)::

      tau = (1/alpha) * (qdot_d - F_hat + Kp*e + Ki*x1)

* Sliding surface (eq. 13): ``s = x1 + sigma1*x1^[phi] + sigma2*e^[gamma]``.

* MFANFTSMC (eqs. 9, 16-18, 20; Kp and Ki cancel)::

      tau = (1/alpha)*(qdot_d - F_hat)
            + (1/(alpha*sigma2*gamma)) * e^[2-gamma] * (1 + sigma1*phi*|x1|**(phi-1))
            + (1/alpha)*(E_hat + lambda)*sgn(s)

  with the adaptive law (eq. 19, errata) ``E_hat_k = E_hat_{k-1} +
  T*sigma2*gamma*|e_k|**(gamma-1)*|s_k|``; the torque of step k uses ``E_hat_{k-1}``,
  and the first step uses the parameter ``E_hat0``.

* NFTSMC: the same law with ``E_hat`` replaced by a constant ``E``.

* TDE2 (beyond the paper; Hsia; Jin & Chang; Van, Ge & Ren 2017): second-order model
  ``ddq = F + tau/M_bar``, estimate ``F_hat_k = ddq_{k-1} - tau_{k-1}/M_bar``, where
  ``ddq_{k-1} = (qdot_k - qdot_{k-1})/T`` is the acceleration over the last sample, i.e.
  the one the applied ``tau_{k-1}`` produced (``ddq(t-L) = (qdot(t) - qdot(t-L))/L`` of the
  classical time-delay control; 0 at k = 0, ``tau_{-1} = 0``). Surface on ``(e, de)``
  with ``de = qdot_d - qdot``: ``s = e + sigma1*e^[phi] + sigma2*de^[gamma]``::

      tau = M_bar*(qddot_d - F_hat
                   + (1/(sigma2*gamma)) * de^[2-gamma] * (1 + sigma1*phi*|e|**(phi-1))
                   + (E_hat + lambda)*sgn(s))

  and ``E_hat_k = E_hat_{k-1} + T*sigma2*gamma*|de_k|**(gamma-1)*|s_k|``.

  Derivation (sign check): with ``e = q_d - q``, ``d(de)/dt = qddot_d - ddq =
  qddot_d - F - tau/M_bar``. Inserting tau gives ``d(de)/dt = (F_hat - F)
  - (1/(sigma2*gamma))*de^[2-gamma]*(1 + sigma1*phi*|e|**(phi-1)) - (E_hat + lambda)*sgn(s)``.
  Since ``d/dt de^[gamma] = gamma*|de|**(gamma-1)*d(de)/dt`` and
  ``|de|**(gamma-1) * de^[2-gamma] = de``,
  ``ds/dt = de*(1 + sigma1*phi*|e|**(phi-1)) + sigma2*gamma*|de|**(gamma-1)*d(de)/dt
  = sigma2*gamma*|de|**(gamma-1) * ((F_hat - F) - (E_hat + lambda)*sgn(s))``,
  so ``s*ds/dt <= -sigma2*gamma*|de|**(gamma-1)*lambda*|s|`` once ``E_hat`` bounds the
  estimation error: s is driven to 0, exactly as in the paper's first-order proof with
  (x1, x2) replaced by (e, de).

  Stability of the estimate (J the effective joint inertia, ``J*ddq = tau + h`` with h
  slowly varying): ``tau_k = tau_{k-1} - M_bar*ddq_{k-1} + M_bar*v_k`` and
  ``ddq_{k-1} = (tau_{k-1} + h)/J`` give ``tau_k = (1 - M_bar/J)*tau_{k-1} + ...``: stable
  for ``0 < M_bar < 2*J`` (:func:`tde_stability_ok`), deadbeat at ``M_bar = J``. Pairing
  ``tau_{k-1}`` with the older difference ``(qdot_{k-1} - qdot_{k-2})/T`` instead gives
  ``z**2 - z + M_bar/J`` and halves the bound to ``M_bar < J``; this module does not.

Order of operations per step k (what a recorded step means): read ``q_d, qdot_d,
(qddot_d), q, qdot`` -> ``e_k`` -> ``x1_k`` -> ``F_hat_k`` (from step k-1 values) ->
``s_k`` -> ``tau_unsat`` -> saturate to ``+/-tau_max`` -> (apply) -> ``E_hat`` update
for step k+1.

Adaptive-law options (off by default; the defaults give the paper's law, under which
E_hat never decreases):

* ``E_hat_max``: upper bound, ``E_hat_k = min(E_hat_k, E_hat_max)`` (default inf).
* ``leakage`` (1/s): sigma-modification towards ``E_hat0``,
  ``dE_hat/dt = rate - leakage*(E_hat - E_hat0)``, discretised exactly for the leak:
  ``E_hat_k = E_hat0 + (E_hat_{k-1} - E_hat0)*exp(-leakage*T) + T*rate_k``, so E_hat never
  falls below ``E_hat0`` (default 0: no leak).
* ``dead_zone``: the adaptation is frozen (``rate = 0``) while ``|s_k| <= dead_zone``;
  it acts on the adaptation only, not on the torque (default 0: no dead-zone).

What a law declares (class attributes and classmethods of :class:`JointController`; the node,
the tuner and replay ask the law and never branch on its name):

* ``gains_type``: its frozen gains dataclass; :meth:`~JointController.gain_keys` are its fields
  with their YAML names, and :meth:`~JointController.gain_parameters` the node's
  ``gain_<key>`` (lower-cased) override parameters, one per key;
* ``search_space``: what the gain tuner searches (a subset of the gain keys);
* ``uses_qddot_d``: whether :meth:`~JointController.step` reads ``qddot_d`` (False for the
  first-order laws; replay can rebuild their reference from a recorded ``controller_state``);
* ``needs_joint_inertia`` and :meth:`~JointController.startup_checks`: the conditions the node
  logs once at start-up (tde2: ``M_bar < 2*J``, J the joint's effective inertia from the model).

Registry: controller classes are registered under the entry-point group
``exo_control.controllers`` (name -> ``module:Class``); the built-in ones are ``mfc``,
``nftsmc``, ``mfanftsmc`` and ``tde2``. A third-party distribution registers its own
:class:`JointController` subclass (whose ``name`` equals the entry-point name) the same
way. :data:`CONTROLLERS` is the read-only name -> class mapping, built at import.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field, fields
from importlib.metadata import entry_points
import math
from math import copysign, exp, fabs, isfinite
from numbers import Real
from types import MappingProxyType
from typing import ClassVar, Mapping, NamedTuple
import warnings

__all__ = [
    'FIELDS', 'StepRecord', 'ENTRY_POINT_GROUP',
    'MFCGains', 'NFTSMCGains', 'MFANFTSMCGains', 'TDE2Gains',
    'StartupCheck', 'JointController', 'MFC', 'NFTSMC', 'MFANFTSMC', 'TDE2',
    'CONTROLLERS', 'controller_names', 'make_controller', 'tde_stability_ok',
    'SearchRange', 'search_space',
]

#: Names of the step-record fields, in the order bags store them (public contract).
FIELDS = ('q_d', 'qdot_d', 'q', 'qdot', 'e', 'x1', 's', 'E_hat', 'F_hat', 'tau_unsat', 'tau')

#: Entry-point group of the controller registry.
ENTRY_POINT_GROUP = 'exo_control.controllers'


class StepRecord(NamedTuple):
    """
    What one controller step saw and computed (fields in :data:`FIELDS` order).

    Attributes
    ----------
    q_d, qdot_d : float
        Desired position (rad) and velocity (rad/s) of step k.
    q, qdot : float
        Measured position and velocity of step k.
    e : float
        Tracking error ``q_d - q`` (= x2).
    x1 : float
        Integral of the error, ``x1_{k-1} + T*e_k``.
    s : float
        Sliding variable of step k (computed for every law from its sigma parameters).
    E_hat : float
        Switching gain used in this step's torque: ``E_hat_{k-1}`` for the adaptive laws,
        the constant E for NFTSMC, 0 for MFC.
    F_hat : float
        Time-delay estimate of the lumped dynamics used in this step.
    tau_unsat : float
        Torque before saturation (N m).
    tau : float
        Applied torque, ``tau_unsat`` clipped to ``+/-tau_max``.

    """

    q_d: float
    qdot_d: float
    q: float
    qdot: float
    e: float
    x1: float
    s: float
    E_hat: float
    F_hat: float
    tau_unsat: float
    tau: float


class StartupCheck(NamedTuple):
    """
    The outcome of one start-up check of a law (:meth:`JointController.startup_checks`).

    Attributes
    ----------
    ok : bool
        Whether the condition holds.
    message : str
        One line saying what was checked and with which values.

    """

    ok: bool
    message: str


class SearchRange(NamedTuple):
    """
    Where the gain tuner (``ros2 run exo_control tune``) searches one gain.

    Attributes
    ----------
    low, high : float
        Bounds (inclusive), ``0 < low < high`` for a log-uniform range.
    log : bool
        Log-uniform (the range spans decades) or uniform.

    """

    low: float
    high: float
    log: bool = True


# Shared search ranges (YAML keys), the same for every joint type: each spans the decades in
# which the gain of some joint of this leg is useful (alpha: 1/alpha is the torque per unit
# of velocity error per sample, from ~0.05 N m at the ankle to ~1000 N m at the hip).
_ALPHA = SearchRange(1.0e-3, 20.0)
_SIGMA = SearchRange(0.1, 300.0)
# lambda, E, E_hat_max of the first-order laws: the incremental law integrates the switching
# term, which excites an oscillation of about (4/pi)(E_hat + lambda) J/b rad (PAPER_NOTES
# section 5; J/b ~ 0.04..0.4 s on this leg), so above ~0.1 it is a limit cycle, not a gain
_SWITCH = SearchRange(1.0e-6, 0.1)
_LEAK = SearchRange(1.0e-3, 100.0)      # 1/s


# --------------------------------------------------------------------------- checks

def _check_number(name: str, value, *, positive: bool = False, nonnegative: bool = False,
                  allow_inf: bool = False) -> float:
    """Return ``value`` as float, or raise ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f'{name} must be a real number, got {value!r}')
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ValueError(f'{name} must be finite, got {value!r}')
    if positive and not value > 0.0:
        raise ValueError(f'{name} must be > 0, got {value!r}')
    if nonnegative and not value >= 0.0:
        raise ValueError(f'{name} must be >= 0, got {value!r}')
    return value


def _yaml_name(f) -> str:
    return f.metadata.get('yaml', f.name)


def _coerce_fields(obj, rules: Mapping[str, dict]) -> None:
    """Check and float-convert every field of a frozen gains dataclass."""
    for f in fields(obj):
        value = _check_number(_yaml_name(f), getattr(obj, f.name), **rules.get(f.name, {}))
        object.__setattr__(obj, f.name, value)


def _check_surface(sigma1: float, sigma2: float, phi: float, gamma: float,
                   gamma_name: str) -> None:
    if not 1.0 < gamma < 2.0:
        raise ValueError(f'{gamma_name} must satisfy 1 < {gamma_name} < 2, got {gamma!r}')
    if not phi > gamma:
        raise ValueError(f'phi must be > {gamma_name} (= {gamma!r}), got {phi!r}')


def _check_adaptation(E_hat0: float, E_hat_max: float) -> None:
    if E_hat_max < E_hat0:
        raise ValueError(f'E_hat_max must be >= E_hat0 (= {E_hat0!r}), got {E_hat_max!r}')


_POS = {'positive': True}
_NONNEG = {'nonnegative': True}
_TAU = {'positive': True, 'allow_inf': True}
_SURFACE_RULES = {'sigma1': _POS, 'sigma2': _POS, 'phi': _POS, 'p': _POS, 'l': _POS,
                  'gamma': _POS}
_ADAPT_RULES = {'lam': _NONNEG, 'E_hat0': _NONNEG,
                'E_hat_max': {'nonnegative': True, 'allow_inf': True},
                'leakage': _NONNEG, 'dead_zone': _NONNEG}


# --------------------------------------------------------------------------- gains

@dataclass(frozen=True, slots=True)
class MFCGains:
    """
    Gains of the TDE-iPI (MFC) law of one joint.

    Parameters
    ----------
    alpha : float
        Input gain of the ultra-local model (> 0).
    Kp, Ki : float
        iPI proportional and integral gains (>= 0).
    sigma1, sigma2, phi : float
        Sliding-surface parameters (> 0); used by MFC only to record ``s``.
    p, l : float
        Surface exponent ``gamma = p/l`` (errata: 5/3), ``1 < gamma < phi``, ``gamma < 2``.
    tau_max : float
        Torque limit (N m, > 0, may be inf).

    """

    alpha: float
    Kp: float
    Ki: float
    sigma1: float
    sigma2: float
    phi: float
    p: float
    l: float  # noqa: E741 (Table 3's name)
    tau_max: float

    def __post_init__(self):
        _coerce_fields(self, {'alpha': _POS, 'Kp': _NONNEG, 'Ki': _NONNEG, 'tau_max': _TAU,
                              **_SURFACE_RULES})
        _check_surface(self.sigma1, self.sigma2, self.phi, self.gamma, 'p/l')

    @property
    def gamma(self) -> float:
        """Surface exponent ``p/l``."""
        return self.p / self.l


@dataclass(frozen=True, slots=True)
class NFTSMCGains:
    """
    Gains of the constant-switching-gain NFTSMC law of one joint.

    Parameters
    ----------
    alpha : float
        Input gain of the ultra-local model (> 0).
    sigma1, sigma2, phi, p, l : float
        Sliding surface, ``gamma = p/l``, ``1 < gamma < 2``, ``phi > gamma``.
    lam : float
        ``lambda`` of eq. (18) (>= 0; the proof needs > 0).
    E : float
        Constant switching gain (>= 0).
    tau_max : float
        Torque limit (N m, > 0, may be inf).

    """

    alpha: float
    sigma1: float
    sigma2: float
    phi: float
    p: float
    l: float  # noqa: E741
    lam: float = field(metadata={'yaml': 'lambda'})
    E: float
    tau_max: float

    def __post_init__(self):
        _coerce_fields(self, {'alpha': _POS, 'lam': _NONNEG, 'E': _NONNEG, 'tau_max': _TAU,
                              **_SURFACE_RULES})
        _check_surface(self.sigma1, self.sigma2, self.phi, self.gamma, 'p/l')

    @property
    def gamma(self) -> float:
        """Surface exponent ``p/l``."""
        return self.p / self.l


@dataclass(frozen=True, slots=True)
class MFANFTSMCGains:
    """
    Gains of the adaptive MFANFTSMC law of one joint.

    Parameters
    ----------
    alpha : float
        Input gain of the ultra-local model (> 0).
    sigma1, sigma2, phi, p, l : float
        Sliding surface, ``gamma = p/l``, ``1 < gamma < 2``, ``phi > gamma``.
    lam : float
        ``lambda`` (>= 0).
    E_hat0 : float
        Initial adaptive gain (>= 0), used in the first step's torque.
    tau_max : float
        Torque limit (N m, > 0, may be inf).
    E_hat_max : float, optional
        Upper bound of E_hat (default inf: no bound).
    leakage : float, optional
        Leak rate towards E_hat0 in 1/s (default 0: off).
    dead_zone : float, optional
        No adaptation while ``|s| <= dead_zone`` (default 0: off).

    """

    alpha: float
    sigma1: float
    sigma2: float
    phi: float
    p: float
    l: float  # noqa: E741
    lam: float = field(metadata={'yaml': 'lambda'})
    E_hat0: float
    tau_max: float
    E_hat_max: float = math.inf
    leakage: float = 0.0
    dead_zone: float = 0.0

    def __post_init__(self):
        _coerce_fields(self, {'alpha': _POS, 'tau_max': _TAU, **_SURFACE_RULES, **_ADAPT_RULES})
        _check_surface(self.sigma1, self.sigma2, self.phi, self.gamma, 'p/l')
        _check_adaptation(self.E_hat0, self.E_hat_max)

    @property
    def gamma(self) -> float:
        """Surface exponent ``p/l``."""
        return self.p / self.l


@dataclass(frozen=True, slots=True)
class TDE2Gains:
    """
    Gains of the second-order TDE law (``tde2``, not in the paper) of one joint.

    Parameters
    ----------
    m_bar : float
        Constant inertia estimate M_bar (kg m^2, > 0); stable TDE needs ``M_bar < 2*J``.
    sigma1, sigma2, phi, gamma : float
        Surface on (e, de): ``1 < gamma < 2``, ``phi > gamma``, sigmas > 0.
    lam : float
        ``lambda`` in rad/s^2 (>= 0).
    E_hat0 : float
        Initial adaptive gain (rad/s^2, >= 0).
    tau_max : float
        Torque limit (N m, > 0, may be inf).
    E_hat_max, leakage, dead_zone : float, optional
        Adaptive-law options as for :class:`MFANFTSMCGains` (off by default).

    """

    m_bar: float
    sigma1: float
    sigma2: float
    phi: float
    gamma: float
    lam: float = field(metadata={'yaml': 'lambda'})
    E_hat0: float
    tau_max: float
    E_hat_max: float = math.inf
    leakage: float = 0.0
    dead_zone: float = 0.0

    def __post_init__(self):
        _coerce_fields(self, {'m_bar': _POS, 'tau_max': _TAU, **_SURFACE_RULES, **_ADAPT_RULES})
        _check_surface(self.sigma1, self.sigma2, self.phi, self.gamma, 'gamma')
        _check_adaptation(self.E_hat0, self.E_hat_max)


# --------------------------------------------------------------------------- controllers

def _bad_input(q_d, qdot_d, qddot_d, q, qdot):
    """Raise ValueError naming the first non-finite step input."""
    for name, value in (('q_d', q_d), ('qdot_d', qdot_d), ('qddot_d', qddot_d),
                        ('q', q), ('qdot', qdot)):
        if not isfinite(value):
            raise ValueError(f'step input {name} must be finite, got {value!r}')
    raise ValueError('step inputs overflow to a non-finite sum')  # pragma: no cover


class JointController(abc.ABC):
    """
    One joint's controller: construct with gains, then call :meth:`step` every sample.

    Parameters
    ----------
    gains : dataclass
        An instance of the subclass's ``gains_type``.
    dt : float, keyword-only
        Sample time T in seconds (default 1e-3, > 0).

    Raises
    ------
    ValueError
        If ``gains`` is not a ``gains_type`` instance or ``dt`` is not a positive finite
        number (the message names the parameter).

    """

    #: Registry name of the law (also the entry-point name).
    name: ClassVar[str]
    #: Frozen dataclass type the law takes as ``gains``.
    gains_type: ClassVar[type]
    #: The gains the tuner searches (YAML key -> :class:`SearchRange`), per joint type.
    search_space: ClassVar[Mapping[str, SearchRange]] = MappingProxyType({})
    #: Whether :meth:`step` reads ``qddot_d`` (replay can rebuild the reference from the
    #: recorded ``controller_state`` only for a law that does not). True unless a law says
    #: otherwise: the safe answer for a law that does not declare it.
    uses_qddot_d: ClassVar[bool] = True
    #: Whether :meth:`startup_checks` needs the joint's effective inertia J (the node computes
    #: it from the model only for a law that asks for it).
    needs_joint_inertia: ClassVar[bool] = False

    __slots__ = ('_gains', '_dt')

    @classmethod
    def gain_keys(cls) -> tuple[str, ...]:
        """
        Return the law's gain keys as the gains YAML names them.

        ``gains_type``'s fields in order, ``lam`` as ``lambda``: what ``-p gain_<key>:=`` overrides
        (lower-cased) and what :attr:`search_space` may search.
        """
        return tuple(_yaml_name(f) for f in fields(cls.gains_type))

    @classmethod
    def gain_parameters(cls) -> Mapping[str, str]:
        """
        Map ROS parameter name -> gain key.

        ``gain_<key lower-cased>`` for every :meth:`gain_keys` entry (e.g. ``gain_kp`` -> ``Kp``).

        Raises
        ------
        ValueError
            If two keys of the law differ only in case (they would share a parameter).

        """
        out = {}
        for key in cls.gain_keys():
            name = 'gain_' + key.lower()
            if name in out:
                raise ValueError(f'controller {cls.name!r}: gain keys {out[name]!r} and '
                                 f'{key!r} share the parameter name {name}')
            out[name] = key
        return MappingProxyType(out)

    @classmethod
    def startup_checks(cls, gains, joint_inertia: float | None = None, *,
                       joint: str = 'the joint', context: str = '') -> tuple[StartupCheck, ...]:
        """
        Conditions to report once before the first step (none by default).

        Parameters
        ----------
        gains : dataclass
            The ``gains_type`` instance the law will run with.
        joint_inertia : float, optional
            Effective inertia J (kg m^2) of the joint (given when :attr:`needs_joint_inertia`).
        joint : str, keyword-only
            Joint name, for the messages.
        context : str, keyword-only
            Where J was taken (pose, wearer), for the messages.

        Returns
        -------
        tuple of StartupCheck
            ``(ok, message)`` pairs: the caller logs ``message`` as info when ok, as a warning
            otherwise.

        """
        return ()

    def __init__(self, gains, *, dt: float = 1e-3):
        if not isinstance(gains, self.gains_type):
            raise ValueError(f'gains must be a {self.gains_type.__name__} for controller '
                             f'{self.name!r}, got {type(gains).__name__}')
        self._gains = gains
        self._dt = _check_number('dt', dt, positive=True)
        self._setup()
        self.reset()

    @property
    def gains(self):
        """Return the (frozen) gains this controller was built with."""
        return self._gains

    def retune(self, gains) -> None:
        """
        Swap the gains while the law runs: the next :meth:`step` uses ``gains``.

        The law's state stays (the integral ``x1``, the previous sample's ``qdot`` and applied
        ``tau`` of the time-delay estimate, the adaptive gain ``E_hat``); the constants
        precomputed from the gains are computed again (:meth:`_setup`). An estimate ``E_hat``
        (kept in ``_E_hat`` by the sliding laws, with its range ``_E_hat0`` .. ``_E_max``) is
        clamped into the new gains' range ``[E_hat0, E_hat_max]``, where every run of the law
        keeps it; for ``nftsmc``, whose ``E_hat`` is the constant ``E``, that is the new ``E``.
        A retune to equal gains changes nothing, bit for bit. A law with other state derived
        from its gains overrides this method (calling it first).

        Parameters
        ----------
        gains : dataclass
            An instance of ``gains_type``, validated by its constructor as at start
            (:func:`exo_control.gains.gains_for` builds one).

        Raises
        ------
        ValueError
            If ``gains`` is not a ``gains_type`` instance (the controller is left unchanged).

        """
        if not isinstance(gains, self.gains_type):
            raise ValueError(f'gains must be a {self.gains_type.__name__} for controller '
                             f'{self.name!r}, got {type(gains).__name__}')
        self._gains = gains
        self._setup()

    @property
    def dt(self) -> float:
        """Sample time T (s)."""
        return self._dt

    def _setup(self) -> None:
        """Precompute constants from gains and dt (called once by ``__init__``)."""

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget the past: the next :meth:`step` is step k = 0."""

    def lumped_term(self, qdot, qdot_next, tau):
        """
        Return the lumped term ``F`` the law's model needed at a step (for its TDE error).

        The value of ``F`` that makes the law's model exact over the step, given the true
        velocity at the step and at the next step and the torque the law chose (scalars or
        numpy arrays alike). The TDE error of a step is this minus the recorded ``F_hat``.
        None for a law without a time-delay estimate (the default).
        """
        return None

    def lumped_torque_scale(self):
        """Return the torque (N m) per unit of the lumped term, or None (no estimate)."""
        return None

    @abc.abstractmethod
    def step(self, q_d: float, qdot_d: float, qddot_d: float, q: float,
             qdot: float) -> StepRecord:
        """
        Advance one sample and return what was computed.

        Parameters
        ----------
        q_d, qdot_d, qddot_d : float
            Desired position, velocity, acceleration of this step (``qddot_d`` is used
            only by the second-order law).
        q, qdot : float
            Measured position and velocity of this step.

        Returns
        -------
        StepRecord
            The step record; ``tau`` is the torque to apply.

        Raises
        ------
        ValueError
            If an input is not finite (the controller state is left unchanged).

        """


class _SlidingGain:
    """
    Mixin of the sliding laws: a retune keeps ``_E_hat`` in the new gains' range.

    :meth:`JointController.retune`, then ``_E_hat`` clamped into ``[_E_hat0, _E_max]``.
    Methods only, no slots.
    """

    __slots__ = ()

    def retune(self, gains) -> None:
        super().retune(gains)
        self._E_hat = min(max(self._E_hat, self._E_hat0), self._E_max)


class _FirstOrderModel:
    """The TDE error bookkeeping of the first-order model ``dq/dt = F + alpha*tau``."""

    __slots__ = ()

    def lumped_term(self, qdot, qdot_next, tau):
        """``qdot_next - alpha*tau``: the F with which ``tau`` gives the next velocity."""
        return qdot_next - self._alpha * tau

    def lumped_torque_scale(self):
        """``1/alpha`` N m per rad/s of lumped term."""
        return 1.0 / self._alpha


class MFC(_FirstOrderModel, JointController):
    """TDE-iPI model-free controller (paper eq. 5 with the TDE of eq. 7)."""

    name = 'mfc'
    uses_qddot_d = False
    gains_type = MFCGains
    # Kp: below b/J for stability (PAPER_NOTES section 5), 2.5..24 on this leg's joints.
    search_space = MappingProxyType({'alpha': _ALPHA, 'Kp': SearchRange(0.05, 100.0),
                                     'Ki': SearchRange(1.0e-3, 100.0)})
    __slots__ = ('_alpha', '_kp', '_ki', '_s1', '_s2', '_phi', '_gamma', '_tau_max',
                 '_x1', '_qdot_prev', '_tau_prev')

    def _setup(self) -> None:
        g = self._gains
        self._alpha, self._kp, self._ki = g.alpha, g.Kp, g.Ki
        self._s1, self._s2, self._phi, self._gamma = g.sigma1, g.sigma2, g.phi, g.gamma
        self._tau_max = g.tau_max

    def reset(self) -> None:
        self._x1 = 0.0
        self._qdot_prev = None
        self._tau_prev = 0.0

    def step(self, q_d, qdot_d, qddot_d, q, qdot):
        if not isfinite(q_d + qdot_d + q + qdot):
            _bad_input(q_d, qdot_d, 0.0, q, qdot)
        e = q_d - q
        x1 = self._x1 + self._dt * e
        qdot_prev = self._qdot_prev
        if qdot_prev is None:
            qdot_prev = qdot
        alpha = self._alpha
        F_hat = qdot_prev - alpha * self._tau_prev
        s = (x1 + self._s1 * copysign(fabs(x1) ** self._phi, x1)
             + self._s2 * copysign(fabs(e) ** self._gamma, e))
        tau_unsat = (qdot_d - F_hat + self._kp * e + self._ki * x1) / alpha
        tau_max = self._tau_max
        tau = tau_max if tau_unsat > tau_max else (-tau_max if tau_unsat < -tau_max else tau_unsat)
        self._x1 = x1
        self._qdot_prev = qdot
        self._tau_prev = tau
        return StepRecord(q_d, qdot_d, q, qdot, e, x1, s, 0.0, F_hat, tau_unsat, tau)


class _FirstOrderSliding(_SlidingGain, _FirstOrderModel, JointController):
    """Shared step of NFTSMC (constant E) and MFANFTSMC (adaptive E_hat)."""

    #: Whether E_hat adapts (class constant of the concrete laws).
    _adaptive: ClassVar[bool]

    __slots__ = ('_alpha', '_s1', '_s2', '_phi', '_gamma', '_lam', '_tau_max',
                 '_c_eq', '_g_eq', '_s1phi', '_phi_m1', '_k_ad', '_g_ad',
                 '_E_hat0', '_E_max', '_decay', '_dead',
                 '_x1', '_qdot_prev', '_tau_prev', '_E_hat')

    def _setup(self) -> None:
        g = self._gains
        gamma = g.gamma
        self._alpha, self._lam, self._tau_max = g.alpha, g.lam, g.tau_max
        self._s1, self._s2, self._phi, self._gamma = g.sigma1, g.sigma2, g.phi, gamma
        self._c_eq = 1.0 / (g.alpha * g.sigma2 * gamma)
        self._g_eq = 2.0 - gamma
        self._s1phi = g.sigma1 * g.phi
        self._phi_m1 = g.phi - 1.0
        self._k_ad = self._dt * g.sigma2 * gamma
        self._g_ad = gamma - 1.0
        if self._adaptive:
            self._E_hat0 = g.E_hat0
            self._E_max = g.E_hat_max
            self._decay = exp(-g.leakage * self._dt) if g.leakage > 0.0 else 1.0
            self._dead = g.dead_zone
        else:
            self._E_hat0 = g.E
            self._E_max = g.E
            self._decay = 1.0
            self._dead = 0.0

    def reset(self) -> None:
        self._x1 = 0.0
        self._qdot_prev = None
        self._tau_prev = 0.0
        self._E_hat = self._E_hat0

    def step(self, q_d, qdot_d, qddot_d, q, qdot):
        if not isfinite(q_d + qdot_d + q + qdot):
            _bad_input(q_d, qdot_d, 0.0, q, qdot)
        e = q_d - q
        x1 = self._x1 + self._dt * e
        qdot_prev = self._qdot_prev
        if qdot_prev is None:
            qdot_prev = qdot
        alpha = self._alpha
        F_hat = qdot_prev - alpha * self._tau_prev
        abs_x1 = fabs(x1)
        abs_e = fabs(e)
        s = (x1 + self._s1 * copysign(abs_x1 ** self._phi, x1)
             + self._s2 * copysign(abs_e ** self._gamma, e))
        sgn_s = (s > 0.0) - (s < 0.0)
        E_hat = self._E_hat
        tau_unsat = ((qdot_d - F_hat + (E_hat + self._lam) * sgn_s) / alpha
                     + self._c_eq * copysign(abs_e ** self._g_eq, e)
                     * (1.0 + self._s1phi * abs_x1 ** self._phi_m1))
        tau_max = self._tau_max
        tau = tau_max if tau_unsat > tau_max else (-tau_max if tau_unsat < -tau_max else tau_unsat)
        if self._adaptive:
            E_new = E_hat
            if self._decay != 1.0:
                E_new = self._E_hat0 + (E_hat - self._E_hat0) * self._decay
            abs_s = fabs(s)
            if abs_s > self._dead:
                E_new += self._k_ad * abs_e ** self._g_ad * abs_s
            if E_new > self._E_max:
                E_new = self._E_max
            self._E_hat = E_new
        self._x1 = x1
        self._qdot_prev = qdot
        self._tau_prev = tau
        return StepRecord(q_d, qdot_d, q, qdot, e, x1, s, E_hat, F_hat, tau_unsat, tau)


class NFTSMC(_FirstOrderSliding):
    """MFANFTSMC structure with a constant switching gain E (the paper's Fig. 8 comparison)."""

    name = 'nftsmc'
    uses_qddot_d = False
    gains_type = NFTSMCGains
    search_space = MappingProxyType({'alpha': _ALPHA, 'sigma1': _SIGMA, 'sigma2': _SIGMA,
                                     'lambda': _SWITCH, 'E': _SWITCH})
    __slots__ = ()
    _adaptive = False


class MFANFTSMC(_FirstOrderSliding):
    """Model-free adaptive nonsingular fast terminal sliding mode controller (paper eq. 20)."""

    name = 'mfanftsmc'
    uses_qddot_d = False
    gains_type = MFANFTSMCGains
    # E_hat_max, leakage: the adaptive law's bound and leakage (off in the paper's law, which
    # lets E_hat grow without bound).
    search_space = MappingProxyType({'alpha': _ALPHA, 'sigma1': _SIGMA, 'sigma2': _SIGMA,
                                     'lambda': _SWITCH, 'E_hat_max': _SWITCH, 'leakage': _LEAK})
    __slots__ = ()
    _adaptive = True

    @property
    def E_hat(self) -> float:
        """Adaptive gain the next step will use."""
        return self._E_hat


class TDE2(_SlidingGain, JointController):
    """Second-order time-delay-estimation law with an adaptive NFTSM term (not in the paper)."""

    name = 'tde2'
    uses_qddot_d = True
    needs_joint_inertia = True
    gains_type = TDE2Gains
    # m_bar: stable below 2 J (J ~ 0.06 kg m^2 at the ankle .. 8 at the hip A/A); the surface
    # and switching gains act on (e, de) in rad/s^2.
    search_space = MappingProxyType({'m_bar': SearchRange(1.0e-3, 5.0),
                                     'sigma1': SearchRange(0.01, 100.0),
                                     'sigma2': SearchRange(1.0e-3, 10.0),
                                     'lambda': SearchRange(1.0e-3, 100.0),
                                     'E_hat_max': SearchRange(1.0e-3, 100.0),
                                     'leakage': _LEAK})
    __slots__ = ('_m_bar', '_inv_m', '_s1', '_s2', '_phi', '_gamma', '_lam', '_tau_max',
                 '_c_eq', '_g_eq', '_s1phi', '_phi_m1', '_k_ad', '_g_ad', '_inv_dt',
                 '_E_hat0', '_E_max', '_decay', '_dead',
                 '_x1', '_qdot_prev', '_tau_prev', '_E_hat')

    def _setup(self) -> None:
        g = self._gains
        self._m_bar, self._inv_m = g.m_bar, 1.0 / g.m_bar
        self._s1, self._s2, self._phi, self._gamma = g.sigma1, g.sigma2, g.phi, g.gamma
        self._lam, self._tau_max = g.lam, g.tau_max
        self._c_eq = 1.0 / (g.sigma2 * g.gamma)
        self._g_eq = 2.0 - g.gamma
        self._s1phi = g.sigma1 * g.phi
        self._phi_m1 = g.phi - 1.0
        self._k_ad = self._dt * g.sigma2 * g.gamma
        self._g_ad = g.gamma - 1.0
        self._inv_dt = 1.0 / self._dt
        self._E_hat0, self._E_max = g.E_hat0, g.E_hat_max
        self._decay = exp(-g.leakage * self._dt) if g.leakage > 0.0 else 1.0
        self._dead = g.dead_zone

    def reset(self) -> None:
        self._x1 = 0.0
        self._qdot_prev = None
        self._tau_prev = 0.0
        self._E_hat = self._E_hat0

    @property
    def E_hat(self) -> float:
        """Adaptive gain the next step will use."""
        return self._E_hat

    def lumped_term(self, qdot, qdot_next, tau):
        """``(qdot_next - qdot)/T - tau/M_bar``: the F with which ``tau`` gives that change."""
        return (qdot_next - qdot) * self._inv_dt - tau * self._inv_m

    def lumped_torque_scale(self):
        """``M_bar`` N m per rad/s^2 of lumped term."""
        return self._m_bar

    @classmethod
    def startup_checks(cls, gains, joint_inertia=None, *, joint='the joint', context=''):
        """Check the TDE stability condition ``M_bar < 2*J`` (:func:`tde_stability_ok`)."""
        if joint_inertia is None:
            raise ValueError('tde2: the start-up check needs the joint inertia J')
        m_bar, inertia = float(gains.m_bar), float(joint_inertia)
        where = f' ({context})' if context else ''
        if tde_stability_ok(m_bar, inertia):
            return (StartupCheck(True, f'TDE stability condition M_bar < 2 J holds for {joint}: '
                                       f'M_bar = {m_bar:.4g} kg m^2, J = {inertia:.4g} kg m^2'
                                       f'{where}'),)
        inside = f', {context}' if context else ''
        return (StartupCheck(False, f'TDE stability condition M_bar < 2 J violated for {joint}: '
                                    f'M_bar = {m_bar:.4g} kg m^2 >= 2 J = '
                                    f'{2 * inertia:.4g} kg m^2 '
                                    f'(J = {inertia:.4g} kg m^2{inside}): the TDE loop is '
                                    'expected to diverge'),)

    def step(self, q_d, qdot_d, qddot_d, q, qdot):
        if not isfinite(q_d + qdot_d + qddot_d + q + qdot):
            _bad_input(q_d, qdot_d, qddot_d, q, qdot)
        e = q_d - q
        de = qdot_d - qdot
        x1 = self._x1 + self._dt * e
        qdot_prev = self._qdot_prev
        # ddq_{k-1}: the acceleration tau_{k-1} produced, (qdot_k - qdot_{k-1})/T; 0 at k = 0
        ddq_prev = 0.0 if qdot_prev is None else (qdot - qdot_prev) * self._inv_dt
        F_hat = ddq_prev - self._tau_prev * self._inv_m
        abs_e = fabs(e)
        abs_de = fabs(de)
        s = (e + self._s1 * copysign(abs_e ** self._phi, e)
             + self._s2 * copysign(abs_de ** self._gamma, de))
        sgn_s = (s > 0.0) - (s < 0.0)
        E_hat = self._E_hat
        tau_unsat = self._m_bar * (
            qddot_d - F_hat
            + self._c_eq * copysign(abs_de ** self._g_eq, de)
            * (1.0 + self._s1phi * abs_e ** self._phi_m1)
            + (E_hat + self._lam) * sgn_s)
        tau_max = self._tau_max
        tau = tau_max if tau_unsat > tau_max else (-tau_max if tau_unsat < -tau_max else tau_unsat)
        E_new = E_hat
        if self._decay != 1.0:
            E_new = self._E_hat0 + (E_hat - self._E_hat0) * self._decay
        abs_s = fabs(s)
        if abs_s > self._dead:
            E_new += self._k_ad * abs_de ** self._g_ad * abs_s
        if E_new > self._E_max:
            E_new = self._E_max
        self._E_hat = E_new
        self._x1 = x1
        self._qdot_prev = qdot
        self._tau_prev = tau
        return StepRecord(q_d, qdot_d, q, qdot, e, x1, s, E_hat, F_hat, tau_unsat, tau)


def tde_stability_ok(m_bar: float, inertia: float) -> bool:
    """
    Whether a second-order TDE with estimate ``m_bar`` is stable on inertia ``inertia``.

    The one-sample TDE loop of :class:`TDE2` on ``J*ddq = tau + h`` is
    ``tau_k = (1 - M_bar/J)*tau_{k-1} + ...``, stable for ``0 < M_bar < 2*J`` (Hsia;
    Jin & Chang). Necessary, not sufficient: the switching term and unmodelled
    dynamics (joint flexibility, delays) want a margin, e.g. ``M_bar <= J``.

    Parameters
    ----------
    m_bar : float
        Inertia estimate of the controller (kg m^2, > 0).
    inertia : float
        Effective joint inertia J of the plant (kg m^2, > 0).

    Returns
    -------
    bool
        ``m_bar < 2*inertia``.

    Raises
    ------
    ValueError
        If an argument is not a positive finite number.

    """
    m_bar = _check_number('m_bar', m_bar, positive=True)
    inertia = _check_number('inertia', inertia, positive=True)
    return m_bar < 2.0 * inertia


# --------------------------------------------------------------------------- registry

_BUILTIN = (MFC, NFTSMC, MFANFTSMC, TDE2)


def _build_registry() -> Mapping[str, type]:
    """Name -> class from the entry points; built-in laws are always present."""
    registry = {cls.name: cls for cls in _BUILTIN}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda ep: ep.name):
        known = registry.get(ep.name)
        target = f'{known.__module__}:{known.__name__}' if known is not None else None
        if ep.value.replace(' ', '') == target:
            continue
        if ep.name in (cls.name for cls in _BUILTIN):
            warnings.warn(f'{ENTRY_POINT_GROUP}: entry point {ep.name}={ep.value} shadows a '
                          'built-in controller: ignored', RuntimeWarning, stacklevel=2)
            continue
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plug-in must not break the built-in laws
            warnings.warn(f'{ENTRY_POINT_GROUP}: cannot load {ep.name}={ep.value}: {exc}',
                          RuntimeWarning, stacklevel=2)
            continue
        if not (isinstance(cls, type) and issubclass(cls, JointController)):
            warnings.warn(f'{ENTRY_POINT_GROUP}: {ep.name}={ep.value} is not a JointController '
                          'subclass: ignored', RuntimeWarning, stacklevel=2)
            continue
        if getattr(cls, 'name', None) != ep.name:
            warnings.warn(f'{ENTRY_POINT_GROUP}: {ep.value} has name '
                          f'{getattr(cls, "name", None)!r}, not {ep.name!r}: ignored',
                          RuntimeWarning, stacklevel=2)
            continue
        if known is not None and known is not cls:
            warnings.warn(f'{ENTRY_POINT_GROUP}: two classes are registered as {ep.name!r}: '
                          f'keeping {known.__module__}:{known.__name__}',
                          RuntimeWarning, stacklevel=2)
            continue
        registry[ep.name] = cls
    return MappingProxyType(registry)


#: Read-only mapping controller name -> :class:`JointController` subclass.
CONTROLLERS: Mapping[str, type] = _build_registry()


def controller_names() -> tuple[str, ...]:
    """
    Return the registered controller names.

    The built-in ones in paper order, then the others sorted.
    """
    builtin = tuple(cls.name for cls in _BUILTIN)
    return builtin + tuple(sorted(n for n in CONTROLLERS if n not in builtin))


def search_space(name: str) -> Mapping[str, SearchRange]:
    """
    Return the tuner's search space of a registered law (YAML key -> :class:`SearchRange`).

    Raises
    ------
    KeyError
        For an unknown law name.

    """
    return CONTROLLERS[name].search_space


def make_controller(name: str, gains, *, dt: float = 1e-3) -> JointController:
    """
    Build the registered controller ``name`` with ``gains`` and sample time ``dt``.

    Parameters
    ----------
    name : str
        Registry name (see :func:`controller_names`).
    gains : dataclass
        An instance of ``CONTROLLERS[name].gains_type``.
    dt : float, keyword-only
        Sample time in seconds (default 1e-3).

    Returns
    -------
    JointController

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones) or bad gains/dt.

    """
    try:
        cls = CONTROLLERS[name]
    except (KeyError, TypeError):
        raise ValueError(f'unknown controller {name!r} (known: '
                         f'{", ".join(controller_names())})') from None
    return cls(gains, dt=dt)
