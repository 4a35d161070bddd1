<mujoco><worldbody><body name="box"><freejoint/><geom type="box" size="0.05 0.025 0.03"/></body></worldbody></mujoco>
