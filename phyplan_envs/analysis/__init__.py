"""Study tools on the real simulator (unlimited trial budget): not part of the agents' API.

The oracle search here certifies that tasks are solvable and picks the reference constructions;
the scripts in ``benchmarks/`` drive it. An agent under evaluation must not use it.
"""
