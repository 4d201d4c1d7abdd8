from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'exo_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'launch'), sorted(glob('launch/*'))),
        (os.path.join('share', package_name, 'config'), sorted(glob('config/*'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='exo team',
    maintainer_email='exo-team@example.com',
    description=('Launch files, replay regression, reports and the comparison study for the '
                 'exoskeleton graph'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'replay = exo_bringup.replay:main',
            'report = exo_bringup.report:main',
            'study = exo_bringup.study:main',
            'main_job = exo_bringup.main_job:main',
            'foxglove_bridge = exo_bringup.foxglove_bridge:entry',
        ],
    },
)
