<mujoco model="base">
    <!-- Copied from robosuite 1.5.2 (MIT, see ../LICENSE.robosuite.txt) by scripts/prepare_assets.py: meshes decimated to binary STL, torso collision mesh removed. --><asset>
        <mesh name="standard_narrow" file="meshes/standard_narrow.stl" />
        <mesh name="half_round_tip" file="meshes/half_round_tip.stl" />
	<material name="Material_001.001" specular="0.5" shininess="0.25" rgba="0.640000 0.000000 0.000000 1.000000" />
	<material name="Material_002" specular="0.5" shininess="0.25" rgba="0.640000 0.640000 0.640000 1.000000" />
	<mesh name="electric_gripper_base_0" file="meshes/electric_gripper_base_0.stl" />
	<mesh name="electric_gripper_base_1" file="meshes/electric_gripper_base_1.stl" />
	<material name="finger_mat" specular="0.5" shininess="0.25" rgba="0.000000 0.000000 0.000000 1.000000" />
	<material name="Material_001" specular="0.5" shininess="0.25" rgba="0.001651 0.001651 0.001651 1.000000" />
	<mesh name="connector_plate" file="meshes/connector_plate.stl" />
    </asset>
    <actuator>
        <position ctrllimited="true" ctrlrange="-0.0115 0.020833" joint="r_finger_joint" kp="1000" name="gripper_r_finger_joint" forcelimited="true" forcerange="-20 20" />
        <position ctrllimited="true" ctrlrange="-0.020833 0.0115" joint="l_finger_joint" kp="1000" name="gripper_l_finger_joint" forcelimited="true" forcerange="-20 20" />
    </actuator>
    <default>
      <default class="visual">
	<geom contype="0" conaffinity="0" group="1" type="mesh" />
      </default>
    </default>
    <worldbody>
        <body name="gripper_base" pos="0 0 0">
            <site name="ft_frame" pos="0 0 0" size="0.01 0.01 0.01" rgba="1 0 0 1" type="sphere" group="1" />
            <inertial pos="0 0 0" quat="-0.5 0.5 0.5 0.5" mass="0.3" diaginertia="3e-08 2e-08 2e-08" />
	    <geom material="Material_001" mesh="connector_plate" pos="0 0 0.0018" quat="0.7071068 0 0 0.7071068" class="visual" />
	    <geom mesh="electric_gripper_base_0" material="Material_002" pos="0 0 0.0194" quat="0.7071068 0 0 0.7071068" class="visual" />
	    <geom mesh="electric_gripper_base_1" material="Material_001.001" pos="0 0 0.0194" quat="0.7071068 0 0 0.7071068" class="visual" />

            <geom size="0.029 0.05" quat="0 0 0.707107 0.707107" type="cylinder" group="0" name="gripper_base_col" pos="0.004 0.0 0.04" />
            
            <body name="eef" pos="0 0 0.109" quat="0.707105 0 0 -0.707105">
                <site name="grip_site" pos="0 0 0" size="0.01 0.01 0.01" rgba="1 0 0 0.5" type="sphere" group="1" />
                <site name="ee_x" pos="0.1 0 0" size="0.005 .1" quat="0.707105  0 0.707108 0 " rgba="1 0 0 0" type="cylinder" group="1" />
                <site name="ee_y" pos="0 0.1 0" size="0.005 .1" quat="0.707105 0.707108 0 0" rgba="0 1 0 0" type="cylinder" group="1" />
                <site name="ee_z" pos="0 0 0.1" size="0.005 .1" quat="1 0 0 0" rgba="0 0 1 0" type="cylinder" group="1" />
                
                <site name="grip_site_cylinder" pos="0 0 0" size="0.005 10" rgba="0 1 0 0.3" type="cylinder" group="1" />
            </body>
            <body name="l_finger" pos="0 0.01 0.0444">
                <inertial pos="0 0 0" quat="0 0 0 -1" mass="0.02" diaginertia="0.01 0.01 0.01" />
                <joint name="l_finger_joint" pos="0 0 0" axis="0 1 0" type="slide" limited="true" range="-0.0115 0.020833" damping="100" armature="1.0" frictionloss="1.0" />
                <geom name="l_finger" quat="0 0 0 -1" type="mesh" contype="0" conaffinity="0" group="1" mesh="standard_narrow" material="finger_mat" />
                <geom size="0.005 0.00675 0.0375" pos="0 0.01725 0.04" quat="0 0 0 -1" type="box" group="0" conaffinity="1" contype="0" name="l_finger_g0" friction="0 0 0" />
                <geom size="0.005 0.025 0.0085" pos="-0.005 -0.003 0.0083" quat="0 0 0 -1" type="box" group="0" conaffinity="1" contype="0" name="l_finger_g1" friction="0 0 0" />
                <body name="l_finger_tip" pos="0 0.01725 0.075">
                    <inertial pos="0 0 0" quat="0 0 0 1" mass="0.01" diaginertia="0.01 0.01 0.01" />
                    <geom name="l_fingertip_g0_vis" quat="0 0 0 1" type="mesh" contype="0" conaffinity="0" group="1" mesh="half_round_tip" material="finger_mat" />

                    <geom size="0.004 0.004 0.0185" pos="0 -0.0045 -0.015" quat="0 0 0 -1" type="box" group="0" conaffinity="1" contype="0" name="l_fingertip_g0" friction="0 0 0" />
                    <geom size="0.0035 0.004 0.0165" pos="0 -0.0047 -0.017" type="box" conaffinity="1" contype="0" name="l_fingerpad_g0" friction="0 0 0" />
                </body>
            </body>
            <body name="r_finger" pos="0 -0.01 0.0444">
                <inertial pos="0 0 0" mass="0.02" diaginertia="0.01 0.01 0.01" />
                <joint name="r_finger_joint" pos="0 0 0" axis="0 1 0" type="slide" limited="true" range="-0.020833 0.0115" damping="100" armature="1.0" frictionloss="1.0" />
                <geom name="r_finger" type="mesh" contype="0" conaffinity="0" group="1" mesh="standard_narrow" material="finger_mat" />
                <geom size="0.005 0.00675 0.0375" pos="0 -0.01725 0.04" type="box" group="0" conaffinity="1" contype="0" name="r_finger_g0" friction="0 0 0" />
                <geom size="0.005 0.025 0.0085" pos="0.005 0.003 0.0083" type="box" group="0" conaffinity="1" contype="0" name="r_finger_g1" friction="0 0 0" />
                <body name="r_finger_tip" pos="0 -0.01725 0.075">
                    <inertial pos="0 0 0" mass="0.01" diaginertia="0.01 0.01 0.01" />
                    <geom name="r_fingertip_g0_vis" type="mesh" contype="0" conaffinity="0" group="1" mesh="half_round_tip" material="finger_mat" />
                    <geom size="0.004 0.004 0.0185" pos="0 0.0045 -0.015" type="box" group="0" conaffinity="1" contype="0" name="r_fingertip_g0" friction="0 0 0" />
                    <geom size="0.0035 0.004 0.0165" pos="0 0.0047 -0.017" type="box" conaffinity="1" contype="0" name="r_fingerpad_g0" friction="0 0 0" />
                </body>
            </body>
        </body>
    </worldbody>
    <sensor>
        <force name="force_ee" site="ft_frame" />
        <torque name="torque_ee" site="ft_frame" />
    </sensor>
</mujoco>