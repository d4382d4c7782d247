"""Motion-capture import: retarget BVH/FBX takes onto the generic skeleton, cut loops,
find blend points and build bridges (issue 11)."""
