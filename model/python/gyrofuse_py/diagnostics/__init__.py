"""Diagnoses of the network: probes that train it on tasks with a known answer to find what keeps
it from learning. Nothing here is a training recipe, and no weights trained here are saved."""
