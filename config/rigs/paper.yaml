# The paper's rig: the bearing on its housing with the paper's sensor, none of a real rig's own
# sources or measurement chain (every section of a rig file off; docs/rig.md). Equal to the
# default rig: simulate with or without --structure-file config/rigs/paper.yaml is the same
# stream, bit for bit.
{}
