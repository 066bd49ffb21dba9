# Tests of nmd::io (added with the folder's first test).
