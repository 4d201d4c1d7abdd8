"""
The exoskeleton graph's contract and runtime.

* :mod:`exo_graph.contract`: plain names (topics, message types, step length, node names,
  gait modes, intentions); no rclpy import.
* :mod:`exo_graph.qos`: the named QoS profiles of every topic.
* :mod:`exo_graph.stamps`: ``builtin_interfaces/Time`` <-> integer nanoseconds.
* :mod:`exo_graph.runtime`: the executor, sim time and the ``main()`` idiom of every node.
"""
