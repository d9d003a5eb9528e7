"""Smoke test for the GPU machine: versions, devices, and MJX step throughput on a small contact model.

Prints steps/s of a vmapped `mjx.step` for a box pinched by two box fingers on a plane, at a few batch
sizes: a floor for what a grasp rollout can reach on this card. Run on demand, not in CI.
"""
import time

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

XML = """
<mujoco>
  <option timestep="0.002" cone="elliptic" impratio="10"/>
  <default><geom solref="0.004 1"/></default>
  <worldbody>
    <geom name="table" type="plane" size="1 1 .1"/>
    <body name="obj" pos="0 0 0.05"><freejoint/><geom type="box" size=".03 .03 .05" mass=".2"/></body>
    <body name="grip" pos="0 0 0.2" gravcomp="1">
      <joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" axis="0 1 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="rz" type="hinge" axis="0 0 1"/><joint name="ry" type="hinge" axis="0 1 0"/>
      <joint name="rx" type="hinge" axis="1 0 0"/>
      <geom type="box" size=".05 .02 .01" mass=".3"/>
      <body name="f1" pos=".04 0 -.05" gravcomp="1"><joint name="j1" type="slide" axis="-1 0 0" range="0 .05"/>
        <geom type="box" size=".005 .01 .04" mass=".05"/></body>
      <body name="f2" pos="-.04 0 -.05" gravcomp="1"><joint name="j2" type="slide" axis="1 0 0" range="0 .05"/>
        <geom type="box" size=".005 .01 .04" mass=".05"/></body>
    </body>
  </worldbody>
  <actuator>
    <position joint="x" kp="2000"/><position joint="y" kp="2000"/><position joint="z" kp="2000"/>
    <position joint="rz" kp="200"/><position joint="ry" kp="200"/><position joint="rx" kp="200"/>
    <position joint="j1" kp="300"/><position joint="j2" kp="300"/>
  </actuator>
</mujoco>
"""


def main():
    print("jax", jax.__version__, "mujoco", mujoco.__version__, jax.devices())
    m = mujoco.MjModel.from_xml_string(XML)
    mx = mjx.put_model(m)
    d0 = mjx.make_data(mx)
    nsteps = 200

    def rollout(ctrl):
        def body(d, _):
            d = d.replace(ctrl=ctrl)
            return mjx.step(mx, d), d.qpos[2]
        d, z = jax.lax.scan(body, d0, None, length=nsteps)
        return z[-1]

    f = jax.jit(jax.vmap(rollout))
    for batch in (1024, 4096, 16384):
        ctrl = jnp.zeros((batch, m.nu)).at[:, 2].set(-0.12).at[:, 6:].set(0.05)
        f(ctrl).block_until_ready()
        t = time.perf_counter(); f(ctrl).block_until_ready(); dt = time.perf_counter() - t
        print(f"batch {batch}: {batch*nsteps/dt:,.0f} steps/s, {batch/dt:,.0f} rollouts/s of {nsteps} steps")


if __name__ == "__main__":
    main()
