"""fusion_nav: adaptive A* + improved DWA navigation for ROS 2 Jazzy (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'fusion_nav'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    python_requires='>=3.11',
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
        ('share/' + PACKAGE + '/maps', glob('maps/*.yaml') + glob('maps/*.pgm') + glob('maps/*.png')),
    ],
    # The ROS-free core needs only these; rclpy and the message packages come from a ROS 2
    # install or from the `ros` extra (PyPI wheels).
    install_requires=['numpy>=1.26', 'scipy>=1.11', 'numba>=0.59', 'PyYAML>=6', 'Pillow>=10'],
    extras_require={
        'ros': ['ros-jazzy-rclpy[fastrtps]>=7.1', 'ros-jazzy-common-interfaces>=5.3'],
        'plot': ['matplotlib>=3.8'],
    },
    zip_safe=True,
    maintainer='fusion_nav developers',
    maintainer_email='fusion-nav@example.com',
    description='Adaptive A* + improved DWA navigation for ROS 2 Jazzy',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'map_loader = fusion_nav.nodes.map_loader:main',
            'global_planner = fusion_nav.nodes.global_planner:main',
            'local_planner = fusion_nav.nodes.local_planner:main',
            'sim_base = fusion_nav.nodes.sim_base:main',
            'fusion_nav = fusion_nav.__main__:main',
            'fusion_nav_launch = fusion_nav.launcher:main',
        ],
    },
)
