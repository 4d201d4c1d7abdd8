"""``ros2 interface VERB``: show (sub-verbs in ``ros2_lite.interface.verb``)."""

from ros2_lite.verb import VerbGroup


class InterfaceVerb(VerbGroup):
    """Show information about ROS interfaces."""

    subverb_group = 'ros2_lite.interface.verb'
