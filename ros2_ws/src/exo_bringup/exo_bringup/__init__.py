"""
Bringup of the exoskeleton graph.

Launch files, bag recorder, replay regression, reports and the comparison study for the
exoskeleton graph.
"""
