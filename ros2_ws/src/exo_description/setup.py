from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'exo_description'


def _tree(folder):
    """data_files entries installing ``folder`` with its sub-folders."""
    out = []
    for dirpath, _, files in sorted(os.walk(folder)):
        if files:
            out.append((os.path.join('share', package_name, dirpath),
                        sorted(os.path.join(dirpath, f) for f in files)))
    return out


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'urdf'), sorted(glob('urdf/*'))),
    ] + _tree('config'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='exo team',
    maintainer_email='exo-team@example.com',
    description=('URDF, modified D-H geometry and kinematics (FK, closed-form IK) of the 12-DOF '
                 'lower-limb exoskeleton'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'generate_urdf = exo_description.generate_urdf:main',
        ],
    },
)
