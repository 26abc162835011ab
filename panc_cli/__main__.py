from panc_cli.cli import main

main()
