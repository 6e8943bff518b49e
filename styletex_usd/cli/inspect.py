"""Placeholder until the `inspect` command lands."""


def register(app) -> None:  # noqa: ANN001
    pass
