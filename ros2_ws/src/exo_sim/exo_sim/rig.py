"""
The simulated rig: the plant with its device and its wearer, built the same way everywhere.

Plain Python (no ROS). The simulator node and the in-process experiment both build their plant
with :func:`build_rig`, so that with the same scenario and seed they step the same device and
the same wearer, bit for bit. Without a device and a wearer the rig is the bare
:class:`exo_sim.plant.ExoPlant`, exactly as before either existed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional, Sequence, Tuple

from exo_description.model import ALL_JOINTS

__all__ = ['EmulatedPlant', 'Measurement', 'Rig', 'build_rig']


class EmulatedPlant:
    """
    The plant as the controllers meet it: commands through the drives, plus the wearer.

    Each step: the wearer's torques are computed from the true state at the start of the step
    (in :meth:`prepare`, before the torques are known: they depend on the state only), the
    commands go through :class:`exo_sim.device.DriveActuation`, and the plant steps with both.
    ``state()`` is the plant's true state.

    Parameters
    ----------
    plant : exo_sim.plant.ExoPlant
    actuation : exo_sim.device.DriveActuation, optional
    wearer : exo_sim.wearer.Wearer, optional

    """

    def __init__(self, plant, *, actuation=None, wearer=None) -> None:
        self.plant = plant
        self.actuation = actuation
        self.wearer = wearer
        self._external = None
        self.wearer_torque: Optional[Tuple[float, ...]] = None

    @property
    def dt(self) -> float:
        return self.plant.dt

    @property
    def torque_limits(self) -> Tuple[float, ...]:
        return self.plant.torque_limits

    def state(self):
        """Return the plant's true joint state, a :class:`exo_sim.plant.PlantState`."""
        return self.plant.state()

    def prepare(self) -> None:
        """Compute the wearer's torques of this step and the plant's state-only terms (once)."""
        if self.wearer is not None and self._external is None:
            st = self.plant.state()
            self._external = self.wearer.torque(st.q, st.qdot)
            self.wearer_torque = tuple(self._external.tolist())
        self.plant.prepare()

    def step(self, torques: Sequence[float]):
        """Advance one step with the controllers' commands (10 values, actuated order)."""
        self.prepare()
        cmd = self.actuation.apply(torques) if self.actuation is not None else torques
        out = self.plant.step(list(cmd), external=self._external)
        self._external = None
        return out

    def close(self) -> None:
        self.plant.close()


class Measurement:
    """Several measurement stages in order (each with ``apply(q, qdot)``), e.g. drive, noise."""

    def __init__(self, *stages) -> None:
        self.stages = tuple(s for s in stages if s is not None)

    def apply(self, q, qdot):
        for stage in self.stages:
            q, qdot = stage.apply(q, qdot)
        return q, qdot


@dataclass
class Rig:
    """
    What :func:`build_rig` made.

    Attributes
    ----------
    plant : ExoPlant or EmulatedPlant
        What the steppers step (``state``, ``prepare``, ``step``, ``close``).
    sensing : exo_sim.device.DriveSensing or None
        The drives' measurement of the true state (None: the controllers read the truth).
    device, wearer :
        The device configuration and the wearer model, or None.

    """

    plant: object
    sensing: object = None
    device: object = None
    wearer: object = None

    @property
    def emulated(self) -> bool:
        """Whether the controllers read something other than the plant's true state."""
        return self.sensing is not None

    def close(self) -> None:
        self.plant.close()


def build_rig(*, actuator_config, device_config=None, wearer_config=None, wearer_seed: int = 0,
              body_mass: float = 75.0, body_height: float = 1.75, dt: float = 1e-3,
              initial_positions: Optional[Mapping[str, float]] = None,
              initial_velocities: Optional[Mapping[str, float]] = None) -> Rig:
    """
    Build the plant, its device and its wearer.

    Parameters
    ----------
    actuator_config : path or mapping
        The drives (:func:`exo_sim.actuators.load_actuator_config`).
    device_config : path, mapping or DeviceConfig, optional
        The device (:func:`exo_sim.device.load_device_config`); None: ideal drives.
    wearer_config : path, mapping or WearerConfig, optional
        The wearer (:func:`exo_sim.wearer.load_wearer_config`); None: a rigid wearer.
    wearer_seed : int
        Seed of the wearer's stride-to-stride variation.
    body_mass, body_height, dt, initial_positions, initial_velocities :
        As :class:`exo_sim.plant.ExoPlant`.

    Raises
    ------
    ValueError
        A bad configuration (one line naming the file and the field).

    """
    from exo_sim.plant import ExoPlant
    device = wearer = None
    stick_slip = None
    if device_config is not None:
        from exo_sim.device import DeviceConfig, load_device_config, stick_slip_arrays
        device = device_config if isinstance(device_config, DeviceConfig) \
            else load_device_config(device_config)
        stick_slip = stick_slip_arrays(device)
    if wearer_config is not None:
        from exo_sim.wearer import load_wearer_config, Wearer, WearerConfig
        config = wearer_config if isinstance(wearer_config, WearerConfig) \
            else load_wearer_config(wearer_config)
        wearer = Wearer(config, dt=dt, seed=wearer_seed)
    plant = ExoPlant(body_mass=body_mass, body_height=body_height,
                     actuator_config=actuator_config, dt=dt,
                     initial_positions=initial_positions,
                     initial_velocities=initial_velocities, stick_slip=stick_slip)
    if device is None and wearer is None:
        return Rig(plant=plant)
    actuation = sensing = None
    if device is not None:
        from exo_sim.device import DriveActuation, DriveSensing
        actuation = DriveActuation(device, dt=dt, limits=plant.torque_limits)
        sensing = DriveSensing(device, dt=dt, joints=ALL_JOINTS)
    return Rig(plant=EmulatedPlant(plant, actuation=actuation, wearer=wearer), sensing=sensing,
               device=device, wearer=wearer)
