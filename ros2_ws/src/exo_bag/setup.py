from setuptools import find_packages, setup

package_name = 'exo_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='exo team',
    maintainer_email='exo-team@example.com',
    description='rosbag2-compatible MCAP bags: writer, reader, recovery, the recorder and player '
                'executables and the ros2 bag verb',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = exo_bag.recorder:main',
            'player = exo_bag.player:main',
        ],
        # the `ros2 bag` verb of the project's ros2 command (tools/ros2_lite), found through
        # this package's egg-info on the overlay's PYTHONPATH
        'ros2_lite.verb': [
            'bag = exo_bag.verb:BagVerb',
        ],
    },
)
