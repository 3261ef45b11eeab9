"""Run the command line interface: ``python -m injurycli``."""

from injurycli.cli import program

if __name__ == "__main__":
    program()
