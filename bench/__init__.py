"""Benchmarks (``make bench``): every ``bench/bench_*.py`` exposes ``main()``."""
