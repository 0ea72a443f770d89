"""Benchmarks run by ``drawbot-bench``; each module prints a table against the paper."""
