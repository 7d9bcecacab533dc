<!-- Kinematics-only copy of robosuite 1.5.2's hand MJCF (MIT): meshes -> spheres. -->
<mujoco model="fourier right hand">
  <statistic center="0.3 0 0.4" extent="1" />
  <compiler angle="radian" meshdir="./" autolimits="true" />

  <visual>
      <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0" />
      <rgba haze="0.15 0.25 0.35 1" />
      <global azimuth="120" elevation="20" />
  </visual>

  <default>
      <joint damping="100" />
      <muscle ctrllimited="true" ctrlrange="0 100" />
      <motor ctrllimited="true" ctrlrange="-3 3" gear="1" />
      <position ctrllimited="true" kp="1" />
  </default>

  <asset>
    <material name="site_right_hand" rgba="0.1882 0.1882 0.1882 0" />

    <material name="r_base_material" rgba="0 0 0 1" />
    <material name="r_thumb_material" rgba="0 0 0 1" />
    <material name="r_index_material" rgba="0 0 0 1" />
    <material name="r_middle_material" rgba="0 0 0 1" />
    <material name="r_ring_material" rgba="0 0 0 1" />
    <material name="r_pinky_material" rgba="0 0 0 1" />

    <material name="r_thumb_distal_material" rgba="0 0 0 1" />
  </asset>

  <worldbody>
    <body name="right_hand" pos="0 0 0" quat="0.7071068 0.7071068 0 0">
      <site name="ft_frame" pos="0 0 0" size="0.01 0.01 0.01" rgba="1 0 0 0" type="sphere" group="1" />
      
      <body name="eef" pos="0 0 0" quat="0.707 0. -0.707 0.">
          <site name="grip_site" pos="0 0 0" size="0.01 0.01 0.01" rgba="1 1 0 1" type="sphere" group="2" />
          <site name="ee_x" pos="0.1 0 0" size="0.005 .1" quat="0.707105  0 0.707108 0 " rgba="1 0 0 0" type="cylinder" group="1" />
          <site name="ee_y" pos="0 0.1 0" size="0.005 .1" quat="0.707105 0.707108 0 0" rgba="0 1 0 0" type="cylinder" group="1" />
          <site name="ee_z" pos="0 0 0.1" size="0.005 .1" quat="1 0 0 0" rgba="0 0 1 0" type="cylinder" group="1" />
          
          <site name="grip_site_cylinder" pos="0 0 0" quat="-0.5 -0.5 -0.5 0.5" size="0.005 0.5" rgba="0 1 0 0.3" type="cylinder" group="1" />
      </body>

      
      <body quat="0.5 -0.5 0.5 0.5">
      <body name="r_palm" pos="0 0 0">
        <geom name="r_palm_vis" type="sphere" material="r_base_material" group="1" contype="0" conaffinity="0" size="0.002" />
        <geom name="r_palm_col" type="sphere" mass="0.5" size="0.002" />
        
        
        <body name="r_thumb" pos="0. 0. 0.">
          <body name="R_thumb_proximal_base_link" pos="0.021995 0.015502 -0.024995" quat="-3.67321e-06 1 0 0">
            <joint name="R_thumb_proximal_yaw_joint" pos="0 0 0" axis="0 0 -1" range="0 1.74" actuatorfrcrange="-10 10" damping="1" />
            <geom name="R_thumb_proximal_base_link_vis" type="sphere" material="r_thumb_material" group="1" contype="0" conaffinity="0" size="0.002" />
            <geom name="R_thumb_proximal_base_link_col" type="sphere" mass="0.5" size="0.002" />

            <body name="R_thumb_proximal_link" pos="0.02175 0 0" quat="0.70707 0.707143 4.31666e-06 -4.31711e-06">
              <joint name="R_thumb_proximal_pitch_joint" pos="0 0 0" axis="0 0 1" range="0 1.22" actuatorfrcrange="-10 10" damping="1" />
              <geom name="R_thumb_proximal_link_vis" type="sphere" material="r_thumb_material" group="1" contype="0" conaffinity="0" size="0.002" />
              <geom name="R_thumb_proximal_link_col" type="sphere" mass="0.5" size="0.002" />
              <site name="site_R_thumb_proximal_link" size="0.01" material="site_right_hand" />
              <body name="R_thumb_distal_link" pos="0.061444 0.0082822 0" quat="1 0 0 6.105e-06">
                <joint name="R_thumb_distal_joint" pos="0 0 0" axis="0 0 1" range="0 1.23" actuatorfrcrange="-10 10" damping="1" />
                <geom name="R_thumb_distal_link_vis" type="sphere" material="r_thumb_material" group="1" contype="0" conaffinity="0" size="0.002" />
                <geom name="R_thumb_distal_link_col" type="sphere" mass="0.5" size="0.002" />
                <site name="site_R_thumb_distal_link" size="0.01" material="site_right_hand" />
              </body>
            </body>
          </body>
        </body>
        

        
        <body name="l_index" pos="0 0 0">
          <body name="R_index_proximal_link" pos="0.026864 0.012307 -0.095892" quat="2.00728e-05 -0.725387 -2.80225e-05 0.688341">
            <joint name="R_index_proximal_joint" pos="0 0 0" axis="0 0 -1" range="0 1.57" actuatorfrcrange="-10 10" damping="1" />
            <geom name="R_index_proximal_link_vis" type="sphere" material="r_index_material" group="1" contype="0" conaffinity="0" size="0.002" />
            <geom name="R_index_proximal_link_col" type="sphere" mass="0.5" size="0.002" />
            <site name="site_R_index_proximal_link" size="0.01" material="site_right_hand" />

            <body name="R_index_intermediate_link" pos="0.031532 -0.0054551 0">
              <joint name="R_index_intermediate_joint" pos="0 0 0" axis="0 0 -1" range="0 1.74" actuatorfrcrange="-10 10" damping="1" />
              <geom name="R_index_intermediate_link_vis" type="sphere" material="r_index_material" group="1" contype="0" conaffinity="0" size="0.002" />
              <geom name="R_index_intermediate_link_col" type="sphere" mass="0.5" size="0.002" />
              <site name="site_R_index_intermediate_link" size="0.01" material="site_right_hand" />

            </body>
          </body>
        </body>
        

        
        <body name="l_middle" pos="0 0 0">
          <body name="R_middle_proximal_link" pos="0.0084962 0.012307 -0.097896" quat="3.09284e-05 -0.707113 -3.61231e-05 0.707101">
            <joint name="R_middle_proximal_joint" pos="0 0 0" axis="0 0 -1" range="0 1.57" actuatorfrcrange="-10 10" damping="1" />
            <geom name="R_middle_proximal_link_vis" type="sphere" material="r_middle_material" group="1" contype="0" conaffinity="0" size="0.002" />
            <geom name="R_middle_proximal_link_col" type="sphere" mass="0.5" size="0.002" />
            <site name="site_R_middle_proximal_link" size="0.01" material="site_right_hand" />

            <body name="R_middle_intermediate_link" pos="0.031662 -0.0046408 0">
              <joint name="R_middle_intermediate_joint" pos="0 0 0" axis="0 0 -1" range="0 1.74" actuatorfrcrange="-10 10" damping="1" />
              <geom name="R_middle_intermediate_link_vis" type="sphere" material="r_middle_material" group="1" contype="0" conaffinity="0" size="0.002" />
              <geom name="R_middle_intermediate_link_col" type="sphere" mass="0.5" size="0.002" />
              <site name="site_R_middle_intermediate_link" size="0.01" material="site_right_hand" />

            </body>
          </body>
        </body>
        

        
        <body name="l_ring" pos="0 0 0">
          <body name="R_ring_proximal_link" pos="-0.009965 0.012307 -0.097841" quat="-2.66449e-06 -0.688341 -2.52842e-06 0.725387">
            <joint name="R_ring_proximal_joint" pos="0 0 0" axis="0 0 -1" range="0 1.57" actuatorfrcrange="-10 10" damping="1" />
            <geom name="R_ring_proximal_link_vis" type="sphere" material="r_ring_material" group="1" contype="0" conaffinity="0" size="0.002" />
            <geom name="R_ring_proximal_link_col" type="sphere" mass="0.5" size="0.002" />
            <site name="site_R_ring_proximal_link" size="0.01" material="site_right_hand" />
            <body name="R_ring_intermediate_link" pos="0.031531 -0.0054572 0">
              <joint name="R_ring_intermediate_joint" pos="0 0 0" axis="0 0 -1" range="0 1.74" actuatorfrcrange="-10 10" damping="1" />
              <geom name="R_ring_intermediate_link_vis" type="sphere" material="r_ring_material" group="1" contype="0" conaffinity="0" size="0.002" />
              <geom name="R_ring_intermediate_link_col" type="sphere" mass="0.5" size="0.002" />
              <site name="site_R_ring_intermediate_link" size="0.01" material="site_right_hand" />
            </body>
          </body>
        </body>
        

        
        <body name="l_pinky" pos="0 0 0">
          <body name="R_pinky_proximal_link" pos="-0.028232 0.012307 -0.095916" quat="3.85697e-05 -0.669139 -1.12538e-05 0.743137">
            <joint name="R_pinky_proximal_joint" pos="0 0 0" axis="0 0 -1" range="0 1.57" actuatorfrcrange="-10 10" damping="1" />
            <geom name="R_pinky_proximal_link_vis" type="sphere" material="r_pinky_material" group="1" contype="0" conaffinity="0" size="0.002" />
            <geom name="R_pinky_proximal_link_col" type="sphere" mass="0.5" size="0.002" />
            <site name="site_R_pinky_proximal_link" size="0.01" material="site_right_hand" />
            <body name="R_pinky_intermediate_link" pos="0.031338 -0.0064763 0" quat="1 0 0 3.3988e-05">
              <joint name="R_pinky_intermediate_joint" pos="0 0 0" axis="0 0 -1" range="0 1.74" actuatorfrcrange="-10 10" damping="1" />
              <geom name="R_pinky_intermediate_link_vis" type="sphere" material="r_pinky_material" group="1" contype="0" conaffinity="0" size="0.002" />
              <geom name="R_pinky_intermediate_link_col" type="sphere" mass="0.5" size="0.002" />
              <site name="site_R_pinky_intermediate_link" size="0.01" material="site_right_hand" />
            </body>
          </body>
        </body>
        
      </body>
      </body>
      
    </body>
  </worldbody>

  <actuator>
    <position joint="R_pinky_intermediate_joint" name="R_pinky_intermediate_joint_drive" ctrlrange="0 1.74" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_pinky_proximal_joint" name="R_pinky_proximal_joint_drive" ctrlrange="0 1.57" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_ring_intermediate_joint" name="R_ring_intermediate_joint_drive" ctrlrange="0 1.74" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_ring_proximal_joint" name="R_ring_proximal_joint_drive" ctrlrange="0 1.57" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_middle_intermediate_joint" name="R_middle_intermediate_joint_drive" ctrlrange="0 1.74" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_middle_proximal_joint" name="R_middle_proximal_joint_drive" ctrlrange="0 1.57" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_index_intermediate_joint" name="R_index_intermediate_joint_drive" ctrlrange="0 1.74" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_index_proximal_joint" name="R_index_proximal_joint_drive" ctrlrange="0 1.57" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_thumb_distal_joint" name="R_thumb_distal_joint_drive" ctrlrange="0 1.23" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_thumb_proximal_pitch_joint" name="R_thumb_proximal_pitch_joint_drive" ctrlrange="0 1.22" kp="2" forcelimited="true" forcerange="-20 20" />
    <position joint="R_thumb_proximal_yaw_joint" name="R_thumb_proximal_yaw_joint_drive" ctrlrange="0 1.74" kp="4" forcelimited="true" forcerange="-20 20" />
  </actuator>

  <sensor>
        <force name="force_ee" site="ft_frame" />
        <torque name="torque_ee" site="ft_frame" />
  </sensor>
</mujoco>
