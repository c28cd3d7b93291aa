<mujoco><include file="parts/latin1.xml"/></mujoco>
