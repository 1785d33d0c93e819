"""The GyroFlow+ network (Li et al., IJCV 2024) in PyTorch: definition, losses, data, training,
ONNX export and int8 quantization.

Modules: :mod:`.config` (the two sizes, ``full`` and ``mobile``, from one definition),
:mod:`.layers` (warping, cost volume, resizing of flows), :mod:`.model` (encoder, decoder, SGF,
HD), :mod:`.homography` (motion bases, the exportable subspace projection, the 3×3 fit),
:mod:`.losses` (photometric L1 + SSIM, census, smoothness, forward–backward occlusion),
:mod:`.data` (training pairs with the gyro field of ``gyrofuse-core``), :mod:`.train`,
:mod:`.export`, :mod:`.quantize`, :mod:`.predict` (predictions ``gyrofuse eval`` scores).

Conventions, everywhere in this package: tensors are ``(N, C, H, W)``; frames are RGB in
``[0, 1]`` (8-bit / 255); a flow ``F`` from frame a to frame b has channel 0 = ``dx`` and 1 =
``dy`` in pixels of the tensor it lives on, and maps pixel ``p`` of a (origin at the centre of
the top-left pixel) to ``p + F(p)`` in b; the gyro field is ``gyrofuse-core``'s forward (a → b)
or backward (b → a) field with the same convention.
"""
