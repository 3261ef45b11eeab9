"""Run the command line interface: ``python -m injurycli``."""

from injurycli.cli import main

if __name__ == "__main__":
    main()
