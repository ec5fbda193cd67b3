from pkmbench._entry import script

script()
