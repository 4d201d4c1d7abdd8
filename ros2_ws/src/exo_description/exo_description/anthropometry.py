"""
Mass properties of the wearer's leg segments and of the exoskeleton's own segments.

Plain Python (no ROS).

Wearer
------
Segment masses, centre-of-mass positions and radii of gyration (about the COM, for rotation about
an axis transverse to the segment) follow the anthropometric table of D. A. Winter,
*Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009, Table 4.1 (Dempster's
cadaver data as adapted by Winter):

========  =========================================  ========  ===============  =========
segment   end points                                 mass / M  COM / L (prox.)  k_COM / L
========  =========================================  ========  ===============  =========
thigh     greater trochanter / femoral condyles      0.100     0.433            0.323
leg       femoral condyles / medial malleolus        0.0465    0.433            0.302
foot      lateral malleolus / head of metatarsal II  0.0145    0.50             0.475
========  =========================================  ========  ===============  =========

Winter gives no longitudinal (about the segment's own axis) radius of gyration; the values used
are de Leva's (J. Biomech. 29(9):1223-1230, 1996, male): thigh 0.149 L, shank 0.103 L, foot
0.124 x foot length.

Segment lengths: the thigh and shank lengths are by default Winter's height fractions (Fig. 4.1,
after Drillis & Contini: thigh 0.245 H, leg 0.246 H); the URDF passes the exoskeleton's D-H link
lengths instead, because the wearer's joints are aligned with the device's. The foot segment runs
from the ankle (lateral malleolus) to the head of metatarsal II; it is modelled as reaching
``0.55 x foot length`` forward and the ankle height (0.039 H) down, with foot length 0.152 H (the
metatarsal heads lie about three quarters of the foot length from the heel, the ankle about one
fifth).

Exoskeleton
-----------
The paper gives no masses; ``config/body.yaml`` holds documented plausible values (kg) for a
powered hip-knee-ankle orthosis, loaded by :func:`load_body`.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Mapping, Optional, Tuple

from .model import config_path, finite_number, PathLike, read_yaml_mapping

#: Winter (2009) Table 4.1: (mass fraction of body mass, COM from the proximal end / L,
#: radius of gyration about the COM / L).
WINTER_TABLE: Mapping[str, Tuple[float, float, float]] = {
    'thigh': (0.100, 0.433, 0.323),
    'shank': (0.0465, 0.433, 0.302),
    'foot': (0.0145, 0.50, 0.475),
}
#: de Leva (1996), male: longitudinal radius of gyration / reference length (thigh and shank
#: length; the foot's heel-to-toe length for the foot).
LONGITUDINAL_GYRATION: Mapping[str, float] = {'thigh': 0.149, 'shank': 0.103, 'foot': 0.124}
#: Winter (2009) Fig. 4.1 (Drillis & Contini): segment dimensions / body height.
HEIGHT_FRACTIONS: Mapping[str, float] = {
    'thigh': 0.245, 'shank': 0.246, 'foot_length': 0.152, 'ankle_height': 0.039,
}
#: Forward reach of the ankle -> metatarsal II head segment, as a fraction of foot length.
FOOT_FORWARD_FRACTION = 0.55

#: Names of the exoskeleton's own segments (keys of ``exoskeleton`` in ``config/body.yaml``).
EXO_SEGMENTS: Tuple[str, ...] = ('pelvis_frame', 'hip_aa_drives', 'hip_aa_bracket',
                                 'hip_ei_module', 'thigh_frame', 'shank_frame', 'ankle_aa_yoke',
                                 'foot_plate')

#: Accepted ranges of the wearer's body mass (kg) and height (m).
BODY_MASS_RANGE = (20.0, 250.0)
BODY_HEIGHT_RANGE = (1.0, 2.5)


@dataclass(frozen=True)
class Segment:
    """
    Mass properties of one wearer segment, in segment coordinates.

    Attributes
    ----------
    name : str
        ``'thigh'``, ``'shank'`` or ``'foot'``.
    mass : float
        kg.
    length : float
        Distance between the segment's end points (m).
    com_distance : float
        COM distance from the proximal end along the segment (m).
    gyration_transverse : float
        Radius of gyration about the COM, transverse axes (m).
    gyration_longitudinal : float
        Radius of gyration about the segment's own axis (m).

    """

    name: str
    mass: float
    length: float
    com_distance: float
    gyration_transverse: float
    gyration_longitudinal: float

    @property
    def inertia_transverse(self) -> float:
        """Moment of inertia about a transverse axis through the COM (kg m^2)."""
        return self.mass * self.gyration_transverse ** 2

    @property
    def inertia_longitudinal(self) -> float:
        """Moment of inertia about the segment's own axis (kg m^2)."""
        return self.mass * self.gyration_longitudinal ** 2


@dataclass(frozen=True)
class FootGeometry:
    """
    Ankle-to-metatarsal-head segment of the foot, in the foot frame (x forward, y down).

    Attributes
    ----------
    forward : float
        Forward reach from the ankle to the head of metatarsal II (m).
    down : float
        Ankle height above the sole (m).
    foot_length : float
        Heel-to-toe length (m).

    """

    forward: float
    down: float
    foot_length: float


@dataclass(frozen=True)
class BodyConfig:
    """
    Contents of ``config/body.yaml``.

    Attributes
    ----------
    body_mass : float
        Default wearer mass (kg).
    body_height : float
        Default wearer height (m).
    exo_masses : tuple of (str, float)
        Exoskeleton segment masses (kg), in :data:`EXO_SEGMENTS` order.

    """

    body_mass: float
    body_height: float
    exo_masses: Tuple[Tuple[str, float], ...]

    def exo_mass(self, name: str) -> float:
        """Mass (kg) of exoskeleton segment ``name``."""
        for key, value in self.exo_masses:
            if key == name:
                return value
        raise ValueError(f'exoskeleton segment: unknown name {name!r}; '
                         f'expected one of {EXO_SEGMENTS}')

    @property
    def exo_leg_mass(self) -> float:
        """
        Return the exoskeleton mass of one leg, kg.

        All segments except the pelvis frame and hip A/A drives.
        """
        return sum(v for k, v in self.exo_masses if k not in ('pelvis_frame', 'hip_aa_drives'))


def check_body(body_mass: float, body_height: float) -> Tuple[float, float]:
    """
    Validate the wearer's body mass (kg) and height (m); return them as floats.

    Raises
    ------
    ValueError
        Naming the bad input and the accepted range.

    """
    for name, value, (lo, hi), unit in (('body_mass', body_mass, BODY_MASS_RANGE, 'kg'),
                                        ('body_height', body_height, BODY_HEIGHT_RANGE, 'm')):
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value)):
            raise ValueError(f'{name}: expected a finite number, got {value!r}')
        if not lo <= value <= hi:
            raise ValueError(f'{name}: {value!r} {unit} is outside the accepted range '
                             f'[{lo}, {hi}] {unit}')
    return float(body_mass), float(body_height)


def segment_mass(name: str, body_mass: float) -> float:
    """
    Return Winter's segment mass (kg) of ``'thigh'``, ``'shank'`` or ``'foot'``.

    For the body mass ``body_mass`` (kg).
    """
    if name not in WINTER_TABLE:
        raise ValueError(f'segment: unknown name {name!r}; expected one of {tuple(WINTER_TABLE)}')
    return WINTER_TABLE[name][0] * float(body_mass)


def foot_geometry(body_height: float) -> FootGeometry:
    """Foot dimensions (m) scaled with body height (Winter Fig. 4.1; see module docstring)."""
    foot_length = HEIGHT_FRACTIONS['foot_length'] * body_height
    return FootGeometry(forward=FOOT_FORWARD_FRACTION * foot_length,
                        down=HEIGHT_FRACTIONS['ankle_height'] * body_height,
                        foot_length=foot_length)


def wearer_segments(body_mass: float, body_height: float, thigh_length: Optional[float] = None,
                    shank_length: Optional[float] = None) -> Mapping[str, Segment]:
    """
    Mass properties of the wearer's thigh, shank and foot (one leg).

    Parameters
    ----------
    body_mass : float
        kg.
    body_height : float
        m.
    thigh_length, shank_length : float, optional
        Segment lengths (m); default Winter's height fractions.

    Returns
    -------
    dict
        A new dict ``{'thigh': Segment, 'shank': Segment, 'foot': Segment}``.

    """
    body_mass, body_height = check_body(body_mass, body_height)
    lengths = {
        'thigh': HEIGHT_FRACTIONS['thigh'] * body_height if thigh_length is None else thigh_length,
        'shank': HEIGHT_FRACTIONS['shank'] * body_height if shank_length is None else shank_length,
    }
    for key, val in lengths.items():
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ValueError(f'{key}_length: expected a positive length (m), got {val!r}')
    foot = foot_geometry(body_height)
    lengths['foot'] = math.hypot(foot.forward, foot.down)
    long_ref = {'thigh': lengths['thigh'], 'shank': lengths['shank'], 'foot': foot.foot_length}
    out = {}
    for name, (mass_fr, com_fr, k_fr) in WINTER_TABLE.items():
        length = float(lengths[name])
        out[name] = Segment(name=name, mass=mass_fr * body_mass, length=length,
                            com_distance=com_fr * length, gyration_transverse=k_fr * length,
                            gyration_longitudinal=LONGITUDINAL_GYRATION[name] * long_ref[name])
    return out


def wearer_leg_mass(body_mass: float) -> float:
    """Mass (kg) of one of the wearer's legs (thigh + shank + foot)."""
    return sum(segment_mass(n, body_mass) for n in WINTER_TABLE)


def load_body(path: Optional[PathLike] = None) -> BodyConfig:
    """
    Load ``config/body.yaml`` (default wearer and exoskeleton segment masses).

    Parameters
    ----------
    path : str or pathlib.Path, optional
        Default ``config_path('body.yaml')``.

    Returns
    -------
    BodyConfig

    Raises
    ------
    ValueError
        If the file is missing or malformed.

    """
    path = Path(path) if path is not None else config_path('body.yaml')
    data = read_yaml_mapping(path)
    wearer = data.get('wearer')
    if not isinstance(wearer, dict):
        raise ValueError(f'{path}: wearer: expected a mapping with body_mass_kg and body_height_m')
    mass = finite_number(wearer.get('body_mass_kg'), f'{path}: wearer.body_mass_kg')
    height = finite_number(wearer.get('body_height_m'), f'{path}: wearer.body_height_m')
    try:
        check_body(mass, height)
    except ValueError as exc:
        raise ValueError(f'{path}: wearer: {exc}') from None
    exo = data.get('exoskeleton')
    if not isinstance(exo, dict):
        raise ValueError(f'{path}: exoskeleton: expected a mapping of segment masses')
    unknown = sorted(set(exo) - set(EXO_SEGMENTS))
    if unknown:
        raise ValueError(f'{path}: exoskeleton: unknown segments {unknown}')
    masses = []
    for name in EXO_SEGMENTS:
        value = finite_number(exo.get(name), f'{path}: exoskeleton.{name}')
        if value <= 0:
            raise ValueError(f'{path}: exoskeleton.{name}: mass must be positive, got {value}')
        masses.append((name, value))
    return BodyConfig(body_mass=mass, body_height=height, exo_masses=tuple(masses))
