"""Sub-verbs of ``ros2 interface`` (entry-point group ``ros2_lite.interface.verb``)."""
