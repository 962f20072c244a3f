"""Training experiments: one config, the loop that runs it in a workdir, and what it writes.

Shaped after Acme's ``acme/jax/experiments``: ``config.ExperimentConfig`` holds the whole
run (task, agent, its complete ``NPGConfig``, budget, cadences, backend);
``run_experiment.run`` trains it in a workdir and ``run_experiment.evaluate_workdir``
evaluates its newest checkpoint. The parts: ``environments`` (task names to environment
factories, success), ``agent_setup`` (agent names to learner config, episode conditioner
and demonstrations), ``evaluation`` (held-out seeds, the deterministic policy's episodes),
``checkpointing``, ``metrics``, ``video`` and ``reporting`` (a sweep's Table 1 and Figure 4).
The ``launch`` commands parse flags into an ``ExperimentConfig``; nothing here imports
``launch``.
"""
