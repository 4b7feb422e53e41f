# The particle filter of SPEC §3.
defaults:
  - filter_schema
  - _self_
name: pf
