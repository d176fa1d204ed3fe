"""The sea and the ship: :mod:`.waves` (JONSWAP spectra, RAO tables) and :mod:`.vessel` (the
ship's motion at the crane's mount, regular, irregular or from a motion table). Imports the
rigid-body core (the moving root frame) and nothing above it.
"""
