"""The GyroFlow+ network (Li et al., IJCV 2024) in PyTorch: what its graph holds, and nothing
that trains, exports or probes it (that is :mod:`gyrofuse_py.training` and
:mod:`gyrofuse_py.diagnostics`).

Modules: :mod:`.config` (the two sizes, ``full`` and ``mobile``, from one definition),
:mod:`.layers` (warping, cost volume, resizing of flows), :mod:`.model` (encoder, decoder, SGF,
HD), :mod:`.homography` (motion bases, the exportable subspace projection, the 3×3 fit),
:mod:`.registration` (the HD's registration step, no weights), :mod:`.motion_search` (the search
for independently moving objects after the network, no weights).

Conventions, everywhere in this package: tensors are ``(N, C, H, W)``; frames are RGB in
``[0, 1]`` (8-bit / 255); a flow ``F`` from frame a to frame b has channel 0 = ``dx`` and 1 =
``dy`` in pixels of the tensor it lives on, and maps pixel ``p`` of a (origin at the centre of
the top-left pixel) to ``p + F(p)`` in b; the gyro field is ``gyrofuse-core``'s forward (a → b)
or backward (b → a) field with the same convention.
"""
