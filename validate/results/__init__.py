"""What a run produces and what it is judged against.

:mod:`.tolerances` (every bound, with its derivation), :mod:`.provenance` (versions, revision,
command line), :mod:`.atomic` (a report folder or file written whole or not at all, never over
an earlier one unasked).
"""
