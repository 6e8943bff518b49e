"""Placeholder until the `plan` command lands."""


def register(app) -> None:  # noqa: ANN001
    pass
