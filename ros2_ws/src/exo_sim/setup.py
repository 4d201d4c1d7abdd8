from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'exo_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config'), sorted(glob('config/*'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='exo team',
    maintainer_email='exo-team@example.com',
    description=('PyBullet plant of the exoskeleton (fixed pelvis, geared actuator model) and its '
                 'ROS 2 simulator node'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = exo_sim.entry:sim_node',
        ],
    },
)
