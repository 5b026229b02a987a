"""The Vision Kansformer: the learned obstacle probability map P (paper
Section 3.2). Everything here needs torch; nothing outside this package
imports it at module level, so the geometric planner never loads torch.

Read in this order: ``kan`` (the KAN layer), ``kansformer`` (encoder),
``mamba`` (the Vision Mamba encoder, for Table 4), ``head``
(reconstruction head -> P), ``network`` (encoder and head joined),
``presets``, ``masking``, ``losses``, ``teachers``, ``checkpoint``,
``training``, ``inference``.
"""
