<?xml version='1.0' encoding='UTF-8'?>
<!-- A setup for another observation model (HeadingBeaconObservationModel: heading and beacon signal strength, as
     the authors' FIRMCP setups use) with an omnidirectional robot: refused, naming the model. -->
<LandmarkList>
<landmark id = 1 x = 2.0   y = 0.5  theta = -0.5 />
<landmark id = 2 x = 2.5   y = 0.5  theta = -0.5 />
<landmark id = 1 x = 18.0  y = 19.5  theta = -0.5 />
<landmark id = 2 x = 17.5  y = 19.5  theta = -0.5 />
<landmark id = 3 x = 10.0  y = 7.5  theta = -0.5/>
<landmark id = 4 x = 10.0  y = 12.5  theta = -0.5 />
<landmark id = 5 x = 0.5   y = 10.0  theta = -0.5 />
<landmark id = 6 x = 19.5  y = 10.0  theta = -0.5 />
</LandmarkList>
<ObservationModels>
  <HeadingBeaconObservationModel
    sigma_heading = "0.000001"
    sigma_ss = "0.005"
    />
</ObservationModels>
<MotionModels>
  <!--UnicycleMotionModel
    sigmaV="0.001"
    dt= 0.1
    /> <!--No Noise-->
  <OmnidirectionalMotionModel
    sigmaV="0.0" etaV="0.0" sigmaOmega="0.0" etaOmega="0.0"
    max_linear_velocity= "1.0" max_angular_velocity= "0.60" dt= "0.1"
    />
</MotionModels>
<PlanningProblem>
    <Environment
        environmentFile = "./Models/box_world.obj"
    />
    <Robot
        robotFile = "./Models/robot.obj"
    />
    <StartPose x = "2" y = "2" theta = "0" />
    <FIRMNodes minNodes = "20" />
    <KidnappedState x = 5 y = 15 theta = 1.57 />
</PlanningProblem>
<GoalList>
    <GoalPose  x = "17.0"   y = "17.0"  theta = "0" />
</GoalList>
