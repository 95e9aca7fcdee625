"""Benchmarks behind ``rmgeco bench``."""
