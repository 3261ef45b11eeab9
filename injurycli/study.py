"""Alias of :mod:`injurycli.apps.study`, kept so ``python -m injurycli.study`` still runs."""

import sys

from injurycli.apps import study as _module

if __name__ == "__main__":
    sys.exit(_module.main())
else:
    sys.modules[__name__] = _module
