from glob import glob

from setuptools import find_packages, setup

package_name = 'nermo_policy'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/tasks', glob('config/tasks/*.yaml')),
        ('share/' + package_name + '/config/ppo', glob('config/ppo/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},     # colcon test runs pytest only when the package names it here
    zip_safe=False,
    maintainer='NeRmo stack developers',
    maintainer_email='dev@nermo-stack.org',
    description='Foot-polar action decoder (gait clock + leg IK), Gymnasium environment, multifunctional reward, '
                'PPO training/evaluation and the policy node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'decoder_node = nermo_policy.decoder_node:main',
            'policy_node = nermo_policy.policy_node:main',
        ],
    },
)
