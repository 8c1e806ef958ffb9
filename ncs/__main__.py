from ncs.cli.main import entry

entry()
