"""Views of scored logs for people and CI: comparisons of runs, HTML reports, figures.

This layer sits above the library API and below the command line: it reads logs
and saved results through :mod:`injurycli.api` and returns text, values or files;
it prints nothing and knows nothing of click.
"""
