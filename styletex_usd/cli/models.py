"""Placeholder until the `models` command lands."""


def register(app) -> None:  # noqa: ANN001
    pass
