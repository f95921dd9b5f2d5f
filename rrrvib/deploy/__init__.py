"""Deployment of a designed compensator: C99 code for a real-time target, CSV for spreadsheets.

:mod:`.realization` chooses the state-space realisation the target runs, :mod:`.test_vectors`
makes the input signals and their expected outputs, :mod:`.codegen_c` writes the C source,
header and test harness, :mod:`.csv_export` the measured FRFs and the models' frequency
responses as CSV tables; :mod:`.source` reads what they need of a synth artifact and
:mod:`.stage` writes the files.
"""
