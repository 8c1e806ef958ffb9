from ncs.cli import main

main()
