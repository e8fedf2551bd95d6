from setuptools import find_packages, setup

package_name = 'nermo_perception'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},     # colcon test runs pytest only when the package names it here
    zip_safe=False,
    maintainer='NeRmo stack developers',
    maintainer_email='dev@nermo-stack.org',
    description='Stride-windowed FFT features of the IMU stream (the paper Env vectors), as a numpy library and a node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'perception_node = nermo_perception.perception_node:main',
        ],
    },
)
