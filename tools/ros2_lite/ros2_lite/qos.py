"""The ``--qos-*`` options of ``ros2 topic`` (as ros2topic.api.add_qos_arguments)."""

from rclpy.duration import Duration
from rclpy.qos import QoSDurabilityPolicy
from rclpy.qos import QoSHistoryPolicy
from rclpy.qos import QoSLivelinessPolicy
from rclpy.qos import QoSPresetProfiles
from rclpy.qos import QoSProfile
from rclpy.qos import QoSReliabilityPolicy


def add_qos_arguments(parser, entity: str, default_profile: str) -> None:
    """
    Add the ``--qos-*`` options to ``parser``.

    ``--qos-profile``, ``--qos-depth``, ``--qos-history``, ``--qos-reliability``,
    ``--qos-durability``, ``--qos-liveliness`` and its lease duration.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser to add the options to.
    entity : str
        ``'publish'`` or ``'subscribe'`` (for the help texts).
    default_profile : str
        Short key of the preset profile the options modify.

    """
    parser.add_argument(
        '--qos-profile', choices=QoSPresetProfiles.short_keys(), default=default_profile,
        help=f'Quality of service preset profile to {entity} with (default: {default_profile})')
    parser.add_argument(
        '--qos-depth', metavar='N', type=int,
        help=f'Queue size setting to {entity} with (overrides depth value of --qos-profile '
             'option)')
    parser.add_argument(
        '--qos-history', choices=QoSHistoryPolicy.short_keys(),
        help=f'History of samples setting to {entity} with (overrides history value of '
             '--qos-profile option)')
    parser.add_argument(
        '--qos-reliability', choices=QoSReliabilityPolicy.short_keys(),
        help=f'Quality of service reliability setting to {entity} with (overrides reliability '
             'value of --qos-profile option)')
    parser.add_argument(
        '--qos-durability', choices=QoSDurabilityPolicy.short_keys(),
        help=f'Quality of service durability setting to {entity} with (overrides durability '
             'value of --qos-profile option)')
    parser.add_argument(
        '--qos-liveliness', choices=QoSLivelinessPolicy.short_keys(),
        help=f'Quality of service liveliness setting to {entity} with (overrides liveliness '
             'value of --qos-profile option)')
    parser.add_argument(
        '--qos-liveliness-lease-duration-seconds', type=float, metavar='SECONDS',
        help=f'Quality of service liveliness lease duration in seconds to {entity} with '
             '(overrides liveliness lease duration value of --qos-profile option)')


def copy_profile(profile: QoSProfile) -> QoSProfile:
    """Return a copy of ``profile`` (the presets are shared objects: never modify them)."""
    return QoSProfile(
        history=profile.history, depth=profile.depth, reliability=profile.reliability,
        durability=profile.durability, lifespan=profile.lifespan, deadline=profile.deadline,
        liveliness=profile.liveliness,
        liveliness_lease_duration=profile.liveliness_lease_duration,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def qos_overrides_given(args) -> bool:
    """Return True when any ``--qos-*`` option other than the profile was given."""
    return any(getattr(args, name, None) is not None for name in (
        'qos_depth', 'qos_history', 'qos_reliability', 'qos_durability', 'qos_liveliness',
        'qos_liveliness_lease_duration_seconds'))


def qos_profile_from_args(args) -> QoSProfile:
    """Return the profile ``--qos-profile`` names, with the other ``--qos-*`` options applied."""
    profile = copy_profile(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    if args.qos_history is not None:
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_depth is not None:
        if args.qos_depth < 0:
            from ros2_lite.verb import UsageError
            raise UsageError(f'--qos-depth {args.qos_depth}: must not be negative')
        profile.depth = args.qos_depth
    if args.qos_reliability is not None:
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_durability is not None:
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_liveliness is not None:
        profile.liveliness = QoSLivelinessPolicy.get_from_short_key(args.qos_liveliness)
    if args.qos_liveliness_lease_duration_seconds is not None:
        profile.liveliness_lease_duration = Duration(
            nanoseconds=int(args.qos_liveliness_lease_duration_seconds * 1e9))
    return profile
