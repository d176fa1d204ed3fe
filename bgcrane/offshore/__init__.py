"""Offshore operations, the top floor: :mod:`.vessel_rollout` (the crane on the moving ship,
compiled, with winch and AHC), :mod:`.heave` (the AHC cases of a sea state and the heave
reduction), :mod:`.operability` (a sweep's cases, their criteria and the workable sea states).
"""
