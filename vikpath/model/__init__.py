"""The Vision Kansformer: the learned obstacle probability map P (paper
Section 3.2).

The network and its training need torch and import it: read ``kan`` (the
KAN layer), ``kansformer`` (encoder), ``mamba`` (the Vision Mamba encoder,
for Table 4), ``head`` (reconstruction head -> P), ``network`` (encoder and
head joined), ``presets``, ``masking``, ``losses``, ``teachers``,
``checkpoint``, ``training``.

Inference on the CPU needs no torch: ``torch_file`` (reads model files),
``numpy_layers`` and ``numpy_network`` (the same forward pass in numpy and
numba), ``windows`` (large maps window by window), ``inference`` (loading,
engine choice, P), ``probmap_job``. None of these imports torch unless a
model needs it (``--device cuda``, the mamba backbone).
"""
