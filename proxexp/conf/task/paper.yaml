# The paper's task: the object (conf/object/) moved from 45 mm left of the midline to its mirror image.
defaults:
  - task_schema
  - _self_
name: paper
