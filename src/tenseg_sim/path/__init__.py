"""The end-effector path: the paper's grid, its dynamic programming, and the visibility-graph planner.

Main types: :class:`~.planning.PlannedPath` (:func:`.planning.plan`), the grid of :mod:`.grid`, the DP
kernels of :mod:`.dynamic_programming`, the exact shortest path of :mod:`.visibility`.

Documentation: *Path planning* (``docs/path-planning.md``).
"""
