from ncs.cli.main import main

main()
