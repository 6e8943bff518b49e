"""The shipped presets. This folder is installed as the package ``styletex_usd.pipelines``
(see ``[tool.setuptools.package-dir]`` in pyproject.toml); edit the ``.toml`` files here."""
