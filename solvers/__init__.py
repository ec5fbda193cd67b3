"""pkmbench built-in solver plugins (installed as ``pkmbench_solvers``)."""
