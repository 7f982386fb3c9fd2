"""File input and output: atomic writes, and readers/writers of other data formats."""
