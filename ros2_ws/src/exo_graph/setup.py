from setuptools import find_packages, setup

package_name = 'exo_graph'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', ['config/fastdds_loopback.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='exo team',
    maintainer_email='exo-team@example.com',
    description='The graph contract, QoS profiles, stamps and node runtime of the exoskeleton',
    license='Apache-2.0',
)
