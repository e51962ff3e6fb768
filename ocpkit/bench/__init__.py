"""Problem library with reference optima, and the study runner for transcription choices."""
