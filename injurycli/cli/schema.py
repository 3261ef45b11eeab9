"""``injury-score schema``: print a bundled character schema, or generate the CMU humanoid's.

Exit status: 0 done; 2 an unknown schema name, a file that could not be written, or (for
``cmu``) MuJoCo not installed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from injurycli.core.errors import InjuryError
from injurycli.cli.commands import complete_bundled_schema
from injurycli.cli.exits import say_error

MODELINE = "# yaml-language-server: $schema="

SETTINGS = {"help_option_names": ["-h", "--help"], "max_content_width": 100}

EXAMPLES = """\b
Examples:
  injury-score schema show cmu-humanoid > my-humanoid.yaml    a starting point for your own
  injury-score --schema my-humanoid.yaml --check samples/head_first.h5
  injury-score schema cmu -o schemas/cmu-humanoid.yaml        regenerate the bundled file
"""


@click.group("schema", epilog=EXAMPLES, context_settings=SETTINGS)
def schema() -> None:
    """Print a bundled character schema, or generate the CMU humanoid's from its model."""


@schema.command("show", context_settings=SETTINGS)
@click.argument("name", shell_complete=complete_bundled_schema)
def show(name: str) -> None:
    """Print the bundled schema NAME (see injury-score --list-schemas), a starting point for one's own.

    It is printed as stored, with a first line pointing editors at the installed JSON Schema
    (``# yaml-language-server: $schema=...``) wherever the copy is saved.
    """
    from importlib import resources

    from injurycli.files.schema import bundled_schemas, did_you_mean

    bundled = bundled_schemas()
    if name not in bundled:
        say_error(InjuryError(f"not a bundled schema{did_you_mean(name, bundled)}; bundled: "
                               f"{', '.join(bundled)}", key=name))
        sys.exit(2)
    lines = bundled[name].read_text(encoding="utf-8").splitlines(keepends=True)
    if lines and lines[0].startswith(MODELINE):
        lines.pop(0)
    json_schema = Path(str(resources.files("injurycli").joinpath("data/character.schema.json")))
    click.echo(f"{MODELINE}{json_schema}\n" + "".join(lines), nl=False)


@schema.command("cmu", context_settings=SETTINGS)
@click.option("-o", "--output", type=click.Path(dir_okay=False, allow_dash=True), default="-",
              show_default=True, help="The file to write; - for standard output.")
@click.option("--model", type=click.Path(exists=True, dir_okay=False),
              help="The CMU humanoid's MJCF file. Default: the bundled dm_control humanoid_CMU.xml.")
def cmu(output: str, model: str | None) -> None:
    """Generate the schema of dm_control's CMU humanoid (needs the mujoco extra).

    Masses, the femur and tibia long axes and the neck axis are read from the compiled
    model; the bundled schemas/cmu-humanoid.yaml is this command's output.
    """
    from injurycli.engines.cmu_schema import build, to_yaml
    from injurycli.engines.models import load_cmu_humanoid

    try:
        compiled = load_cmu_humanoid(model)
        text = to_yaml(build(compiled))
    except InjuryError as exc:
        say_error(exc)
        sys.exit(2)
    if output == "-":
        click.echo(text, nl=False)
        return
    try:
        with open(output, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        say_error(InjuryError(f"cannot write: {exc.strerror or exc}", file=output))
        sys.exit(2)
