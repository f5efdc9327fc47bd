"""vid2gait.mocap"""
