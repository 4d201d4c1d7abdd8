"""
Measurement noise of the simulated joint sensors (plain numpy, no ROS).

The simulator adds zero-mean Gaussian noise to the positions and velocities of the actuated
joints in the ``/joint_states`` it publishes; the plant's true state is not touched. The noise
comes from one :class:`numpy.random.Generator` seeded by the user, drawn in publication order,
so a lockstep run with noise is as deterministic as one without.

Per published sample, one draw of ``standard_normal((2, n))`` (``n`` noisy joints, in the order
given) gives the position noise (row 0, times ``q_std``) and the velocity noise (row 1, times
``qdot_std``). With both standard deviations 0 nothing is drawn and the values pass through
unchanged (bit for bit).
"""

from __future__ import annotations

import math
from typing import Sequence, Tuple

import numpy as np

__all__ = ['MeasurementNoise']


def _std(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)) or float(value) < 0:
        raise ValueError(f'parameter {name}: expected a finite number >= 0, got {value!r}')
    return float(value)


class MeasurementNoise:
    """
    Gaussian noise on the positions and velocities of some joints of a state vector.

    Parameters
    ----------
    joints : sequence of str
        Names of the state vector's entries, in order (e.g. all 12 joints).
    noisy : sequence of str
        The entries that get noise (e.g. the 10 actuated joints); each must be in ``joints``.
    q_std : float
        Standard deviation of the position noise, rad (>= 0).
    qdot_std : float
        Standard deviation of the velocity noise, rad/s (>= 0).
    seed : int
        Seed of the generator (>= 0).

    Raises
    ------
    ValueError
        On a negative or non-finite standard deviation, a bad seed or an unknown joint.

    """

    def __init__(self, joints: Sequence[str], noisy: Sequence[str], *, q_std: float = 0.0,
                 qdot_std: float = 0.0, seed: int = 0) -> None:
        self.q_std = _std(q_std, 'noise_q_std')
        self.qdot_std = _std(qdot_std, 'noise_qdot_std')
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f'parameter noise_seed: expected an integer >= 0, got {seed!r}')
        joints = list(joints)
        unknown = [j for j in noisy if j not in joints]
        if unknown:
            raise ValueError(f'noisy joints: {unknown} not among {joints}')
        self._index = np.array([joints.index(j) for j in noisy], dtype=int)
        self._size = len(joints)
        self._rng = np.random.default_rng(int(seed))

    @property
    def active(self) -> bool:
        """Whether any noise is added."""
        return self.q_std > 0.0 or self.qdot_std > 0.0

    def apply(self, q: Sequence[float], qdot: Sequence[float]
              ) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
        """
        Return the measured state: ``q`` and ``qdot`` with this sample's noise added.

        Parameters
        ----------
        q, qdot : sequence of float, length ``len(joints)``
            True positions (rad) and velocities (rad/s).

        Returns
        -------
        (tuple, tuple)
            Noisy positions and velocities (the entries not in ``noisy`` unchanged); the
            inputs themselves when :attr:`active` is False.

        """
        if len(q) != self._size or len(qdot) != self._size:
            raise ValueError(f'q, qdot: expected {self._size} values each, got {len(q)} '
                             f'and {len(qdot)}')
        if not self.active:
            return tuple(q), tuple(qdot)
        z = self._rng.standard_normal((2, self._index.size))
        q_out = np.array(q, dtype=float)
        qd_out = np.array(qdot, dtype=float)
        q_out[self._index] += self.q_std * z[0]
        qd_out[self._index] += self.qdot_std * z[1]
        return tuple(q_out.tolist()), tuple(qd_out.tolist())
