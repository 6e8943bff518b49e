"""JSON schemas and the StyleTexAPI USD plugin. This folder is installed as the package
``styletex_usd.schemas`` (see ``[tool.setuptools.package-dir]`` in pyproject.toml); edit the files here."""
