"""Validation of the plans in MuJoCo: replay (open loop, PD, TVLQR) under several simulator
contact models, mismatch metrics, the study and its report, RL baselines (``validate.rl``).

    from validate.replay import replay, load_plan     # replay(plan, controller, sim_contact)
    from validate.metrics import rollout_metrics      # metrics of any simulated Trajectory

Modules: ``sim`` (environment, recording, linearisation), ``controllers`` (one per file),
``replay``, ``metrics``, ``plots``, ``video``, ``study``, ``demo``, ``cli``, ``io``.
Importing ``validate`` imports nothing heavy.
"""
