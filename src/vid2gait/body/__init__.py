"""vid2gait.body"""
