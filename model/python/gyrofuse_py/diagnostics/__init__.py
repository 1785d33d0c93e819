"""Diagnoses of the network: what the loss can reach, what the network learns when told the
answer or given tasks with a known answer, and what the sizes cost. Nothing here is a training
recipe, no weights trained here are saved, and nothing in :mod:`gyrofuse_py.net` or
:mod:`gyrofuse_py.training` imports from here.

Modules: :mod:`.ceiling` (``loss-ceiling``: the loss fitted with no network), :mod:`.oracle`
(the network trained on the ground truth), :mod:`.shift_probe` (can it learn a constant shift),
:mod:`.tasks` and :mod:`.brakes` (the ladder of parts that keep it from learning),
:mod:`.hd_alone` (can the homography decoder learn by itself), :mod:`.sizes` (parameters
and run times of the two sizes).
"""
