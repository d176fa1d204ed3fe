"""The crane moved by oil: :mod:`.drive` (the circuit's parameters and TOML, its valves and
chambers, the crane and bench plants and their stiff solve), :mod:`.kernel` (the drive's
compiled right-hand side and Jacobian), :mod:`.bodies` (the oil's forces on cylinders that are
bodies in a loop model) and :mod:`.cylinder_study` (what the cylinders' masses change).
Imports the crane and everything below it.
"""
