"""Benchmarks: each module has run() that prints its figures (ratios against a baseline run in the same process)."""
