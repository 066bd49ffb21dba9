# nmd::model: the NMD model, its losses, the trainer and the inference pipeline.
# (Populated by the model issue; nothing is built here yet.)
