"""Follower laws from the literature, written against the public interface only
(``formation_mj.FollowerLaw``), to compare with the paper's law on the same scenes."""
