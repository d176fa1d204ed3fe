"""What the trusted engines compute, on the same geometry as bgcrane.

The only modules of the project that import an engine or a co-simulation tool:
:mod:`.pinocchio_backend` (Pinocchio: ``crba``, ``rnea``, ``aba``, the Coriolis matrix, the
Jacobians), :mod:`.mujoco_backend` (MuJoCo: rollouts of an MJCF, energies, the wire tendon),
:mod:`.vessel_backend` (MuJoCo on a prescribed deck), :mod:`.urdf_mujoco` (MuJoCo's own import
of a URDF when no MJCF is given), :mod:`.probes` (what the installed engine does, measured,
never assumed from its version), :mod:`.fmu_export` and :mod:`.cosim` (bgcrane as FMUs, run by
fmpy and libcosim) with :mod:`.fmu_variables`, :mod:`.fmu_build`, :mod:`.fmu_controller` and
:mod:`.fmu_reference` (the crane FMU's variables, the build of an FMU, the hold controller's
FMU, the reference files), :mod:`.fmu_sandbox` (someone else's FMU, run in a child process)
with :mod:`.fmu_description` (its declared variables), :mod:`.mjcf_links` (an MJCF's inertias
as written and as compiled, its geoms as shapes), :mod:`.pinocchio_loops` and
:mod:`.mujoco_loops` (an MJCF with closures; beside them :mod:`.loop_reading`, which reads the
file and imports no engine), :mod:`.mujoco_scene` (a 3-D view's geoms, tendons and body poses),
:mod:`.mujoco_geometry` (a compiled MJCF's bodies, joints and ``mj_fullM``),
:mod:`.mujoco_free_joint` (MuJoCo's free joint in bgcrane's floating coordinates),
:mod:`.mujoco_replay` (MuJoCo replaying joint efforts), :mod:`.mujoco_terms` (MuJoCo's terms at
given states for the formula audits), :mod:`.benchmark_peers` (the performance benchmark's
Pinocchio loops and ``mujoco.rollout``). No module of ``validate/`` outside this package imports
an engine, at any level (``tests/test_validate_layout.py``).
"""
