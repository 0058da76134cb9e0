"""The orchestration layer: stage algorithms run as tasks, with workers, files, progress and plots."""
