from tooluse.cli import main

main()
