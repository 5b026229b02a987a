"""Run the vikpath command line from a checkout: ``python cli.py plan ...``."""

from vikpath.cli import main

if __name__ == "__main__":
    main()
