"""vid2gait.video"""
