"""What the trusted engines compute, on the same geometry as bgcrane.

The only modules of the project that import an engine or a co-simulation tool:
:mod:`.pinocchio_backend` (Pinocchio: ``crba``, ``rnea``, ``aba``, the Coriolis matrix, the
Jacobians), :mod:`.mujoco_backend` (MuJoCo: rollouts of an MJCF, energies, the wire tendon),
:mod:`.vessel_backend` (MuJoCo on a prescribed deck), :mod:`.urdf_mujoco` (MuJoCo's own import
of a URDF when no MJCF is given), :mod:`.probes` (what the installed engine does, measured,
never assumed from its version), :mod:`.fmu_export` and :mod:`.cosim` (bgcrane as FMUs, run by
fmpy and libcosim) with :mod:`.fmu_variables`, :mod:`.fmu_build`, :mod:`.fmu_controller` and
:mod:`.fmu_reference` (the crane FMU's variables, the build of an FMU, the hold controller's
FMU, the reference files), :mod:`.fmu_sandbox` (someone else's FMU, run in a child process).
"""
