"""Placeholder until Preisach lands."""

ITERATIVE_STAGE: dict = {}


def iterative_stage(**kw):
    raise NotImplementedError
