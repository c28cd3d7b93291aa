<robot name="cube"><link name="a"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link></robot>
