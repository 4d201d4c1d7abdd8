from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'exo_gait'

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
    description=('Periodic gait reference (planned ankle path through IK) with the slow-to-fast '
                 'mode switch of eqs. (25)-(26), and its ROS 2 node'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'gait_node = exo_gait.entry:gait_node',
        ],
    },
)
