# Tests of nmd::layers (added with the folder's first test).
