from setuptools import find_packages, setup

package_name = 'nermo_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    package_data={package_name: ['models/*/*']},
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},     # colcon test runs pytest only when the package names it here
    zip_safe=False,
    maintainer='NeRmo stack developers',
    maintainer_email='dev@nermo-stack.org',
    description='MuJoCo digital twin of the NeRmo rat robot: robot model, terrains, GY-521 IMU noise model, '
                'the sim node and the serial bridge to the real robot.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = nermo_sim.sim_node:main',
            'serial_bridge = nermo_sim.serial.bridge_node:main',
            'robot_emulator = nermo_sim.serial.emulator:main',
        ],
    },
)
