from pkmbench.cli import script

script()
