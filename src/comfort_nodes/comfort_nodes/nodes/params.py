"""Re-export of :mod:`track_sim.nodes.params` (the declarative ROS parameter tables).

The module lives in track_sim because track_sim's ``sim_node`` uses it and comfort_nodes depends on
track_sim (not the reverse); this name stays for the comfort nodes, tests and tools that import it.
"""

from track_sim.nodes.params import Param, declare, defaults, descriptor, help_epilog, node_argv, yaml_params

__all__ = ["Param", "declare", "defaults", "descriptor", "help_epilog", "node_argv", "yaml_params"]
