"""``ros2 launch fusion_nav fusion_nav.launch.py [map:=...] [namespace:=robot1] ...``

Starts the four fusion_nav nodes (map_loader, sim_base, global_planner, local_planner; and
the recorder with ``record:=<new bag directory>``) with the launch arguments, node parameters
and params file of ``fusion_nav.stack``, the same description ``scripts/launch.py`` starts its
nodes from; ``respawn:=N`` restarts a node that dies (not sim_base) at most N times. Send
goals on ``goal_pose`` (RViz "2D Goal Pose"). Needs a ROS 2 Jazzy install (launch, launch_ros).
"""
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from fusion_nav import stack
from launch import LaunchDescription


def _nodes(context, *args, **kwargs):
    texts = {a.name: LaunchConfiguration(a.name).perform(context) for a in stack.ARGUMENTS}
    values = stack.parse_arguments(texts)
    params = str(stack.params_file(values))
    namespace = stack.node_namespace(values)
    overrides = stack.node_parameters(values)
    respawns = stack.respawn_limits(values, overrides)
    extra = {'namespace': namespace} if namespace else {}
    return [Node(package='fusion_nav', executable=name, output='screen',
                 parameters=[params, overrides[name]], **extra,
                 **({'respawn': True, 'respawn_max_retries': respawns[name]}
                    if respawns[name] else {}))
            for name in overrides]


def generate_launch_description():
    arguments = [DeclareLaunchArgument(a.name, default_value=a.default,
                                       description=a.description)
                 for a in stack.ARGUMENTS]
    return LaunchDescription(arguments + [OpaqueFunction(function=_nodes)])
