"""Test data for rrrvib users and its own tests.

- :mod:`rrrvib.testing.corpus` -- synthetic "other machines": modal models, exact
  simulations of random, multisine and swept-sine experiments, written in the file formats
  test engineers use, each with its truth (modes, damping, exact FRF) beside it.
"""
