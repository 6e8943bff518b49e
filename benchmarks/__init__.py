"""The benchmarks and what they share with the tests (``evaluate``: measures, planted styles, test
scenes, views). Not installed with ``styletex_usd``: importable from the repository root (pytest puts
it on ``sys.path``; each bench script puts it there itself)."""
