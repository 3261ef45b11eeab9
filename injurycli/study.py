"""Alias of :mod:`injurycli.apps.study`, kept so ``python -m injurycli.study`` still runs."""

from injurycli.apps import study as _module


def __getattr__(name: str):
    return getattr(_module, name)


if __name__ == "__main__":
    _module.main()
