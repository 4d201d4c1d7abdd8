"""Sub-verbs of ``ros2 param`` (entry-point group ``ros2_lite.param.verb``)."""
