"""Everything around the network of :mod:`gyrofuse_py.net` that ships its weights: data, losses,
training, prediction, ONNX export, int8 quantization, and the parity rule its runtimes are held
to.

Modules: :mod:`.data` (training pairs with the gyro field of ``gyrofuse-core``, the runtime's
pre-processing), :mod:`.losses` (photometric L1 + SSIM, census, smoothness, forward–backward
occlusion), :mod:`.checkpoint` (the ``checkpoint.pt`` format), :mod:`.train`, :mod:`.predict`
(predictions ``gyrofuse eval`` scores, validation), :mod:`.export` (the ONNX contract the Rust
runtime loads), :mod:`.quantize` (int8), :mod:`.parity` (how two runs of a searched flow are
compared). Conventions as in :mod:`gyrofuse_py.net`.
"""
