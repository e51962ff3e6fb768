"""The NLP: decision variables and rows assembled in stage order, the built program, duals."""
