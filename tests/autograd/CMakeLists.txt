# Tests of nmd::autograd.
