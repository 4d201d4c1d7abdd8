import os

from setuptools import find_packages, setup

package_name = 'exo_control'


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
    ] + _tree('config'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='exo team',
    maintainer_email='exo-team@example.com',
    description=('TDE-iPI (MFC), NFTSMC and adaptive MFANFTSMC joint controllers and the '
                 'in-process paper experiment (its bag through exo_bag)'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'experiment = exo_control.experiment:main',
            'mfanftsmc_node = exo_control.entry:mfanftsmc_node',
            'tune = exo_control.tune:main',
        ],
        'exo_control.controllers': [
            'mfc = exo_control.laws:MFC',
            'nftsmc = exo_control.laws:NFTSMC',
            'mfanftsmc = exo_control.laws:MFANFTSMC',
            'tde2 = exo_control.laws:TDE2',
        ],
    },
)
