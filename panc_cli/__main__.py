"""`python -m panc_cli`: the same program as the `panc` command."""

from panc_cli.cli import main

if __name__ == "__main__":
    main()
