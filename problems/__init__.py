"""pkmbench built-in problem plugins (installed as ``pkmbench_problems``)."""
