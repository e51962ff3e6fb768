"""What we want and how it becomes an NLP: problems, transcriptions, solvers, solutions."""
