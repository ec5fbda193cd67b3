from pkmbench.cli import main

main()
