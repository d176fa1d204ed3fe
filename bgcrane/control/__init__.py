"""Controllers: :mod:`.lift` (the operator's lift as gravity-compensated PD tracking, the hold
of a pose, the hydraulic lift's valve commands, controls that are functions of time) and
:mod:`.ahc` (active heave compensation of the winch from the motion reference unit). Each
effort is written once and traced into the compiled rollouts. Imports the crane and below.
"""
