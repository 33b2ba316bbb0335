"""The two-stage transformer VAE (paper section 3.2): ``ems.model.motion_model`` (the networks of
Figure 2 and their paths: ``MotionModel``), ``ems.model.paths`` (what a path returns, and the
named noise streams it draws), ``ems.model.layers`` (the distribution-token encoders and the
duration-aware decoder, eq. 1-2) and ``ems.model.prior`` (the transition prior of the natural loss)."""
