"""The global layer: strategies, joint-space planning (OMPL), tip-following and infeasibility proofs.

Main types: :class:`~.strategy.Strategy` (registered in :data:`.strategy.STRATEGIES`),
:func:`.motion_planning.plan_motion`, :func:`.tip_following.follow_tip`, :func:`.feasibility.certify`.

Documentation: *The global layer* (``docs/global-layer.md``).
"""
