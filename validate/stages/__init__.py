"""The checks: one module per kind, each comparing bgcrane with an engine or a reference.

A stage takes a :class:`validate.results.ModelRun`, the model and the run's options, appends
its :class:`validate.results.CheckResult` rows, its JSON data and its report section:
:mod:`.static_check` (M, C, g, ``rnea``, ``aba`` against Pinocchio), :mod:`.geometry` (URDF
against MJCF, the cylinders), :mod:`.trajectories` with :mod:`.scenario_runs` and
:mod:`.diagnosis` (trajectories and energy against MuJoCo: the stage, a scenario run in both
and the runs compared, and why two runs part), :mod:`.wire_laws`,
:mod:`.speed_accuracy`, :mod:`.bond_graphs` (the seed's graphs from their own equations),
:mod:`.floating` (a free-flyer root), :mod:`.vessel` and :mod:`.ahc` (the crane on its vessel,
heave compensation), :mod:`.hydraulics` with :mod:`.hydraulic_checks` (the crane moved by
oil), :mod:`.fmu_import` (someone else's FMU) with :mod:`.fmu_map`, :mod:`.fmu_runs` and
:mod:`.fmu_replays` (its map, its child process, the engines replaying it), :mod:`.loops`
(closed loops three ways) with :mod:`.loop_cases`, :mod:`.loop_runs`, :mod:`.loop_benchmarks`
and :mod:`.loop_report`, :mod:`.performance` (speed against the engines).
"""
