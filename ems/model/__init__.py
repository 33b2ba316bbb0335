"""The two-stage transformer VAE (paper section 3.2): ``ems.model.ems`` (N_avae + N_cvae, Figure 2),
``ems.model.layers`` (the distribution-token encoders and the duration-aware decoder, eq. 1-2) and
``ems.model.prior`` (the transition prior of the natural loss)."""
