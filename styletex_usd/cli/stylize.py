"""Placeholder until the `stylize` command lands."""


def register(app) -> None:  # noqa: ANN001
    pass
