# Tests of nmd::nmd (added with the folder's first test).
