"""Training of ptseg-rs objectness models. Depends on torch; `ptseg_rs` never imports it."""
