"""``ros2 param VERB``: list, get, set, dump (sub-verbs in ``ros2_lite.param.verb``)."""

from ros2_lite.verb import VerbGroup


class ParamVerb(VerbGroup):
    """Various param related sub-commands."""

    subverb_group = 'ros2_lite.param.verb'
